// ug_gripper.ino: reference firmware for the jamming gripper's microcontroller (Arduino Uno/Nano/Pro Micro).
//
// Drives the vacuum pump (MOSFET) and the vent valve (a normally-CLOSED solenoid: energised it vents,
// so a power loss keeps the vacuum behind the pump's check valve and a held payload stays held), reads the load cell through an HX711 and the membrane's vacuum through an analog pressure sensor,
// and speaks the line protocol of docs/hardware.md with the gripper node (gripper_node/mcu.py) at
// 115200 8N1:
//   host -> MCU:  $C*HH close (jam)   $O*HH open (vent)   $T*HH tare   $P*HH ping
//   MCU -> host:  $S,<ms>,<force_n|nan>,<beta>,<valve>,<flags>*HH at 100 Hz
//                 $A,<C|O|T>*HH command taken (T: tare done; P is not answered)   $E,<cmd>,<reason>*HH refused
// HH is the XOR of the characters between '$' and '*', two upper-case hex digits.
//
// Safety: the MCU never vents on its own: a silent host changes nothing, the pump keeps the vacuum
// the host last asked for. A dead HX711
// (not ready for 100 ms) reports force "nan" and the LOAD_CELL flag, never a stale number.
// Library: HX711 by Bogdan Necula (Arduino Library Manager: "HX711").

#include <HX711.h>

const uint8_t PIN_HX711_DOUT = 3;
const uint8_t PIN_HX711_SCK = 2;
const uint8_t PIN_PUMP = 5;        // MOSFET gate: HIGH = pump runs
const uint8_t PIN_VALVE = 6;       // normally-closed vent solenoid: HIGH = venting (release)
const uint8_t PIN_PRESSURE = A0;   // membrane gauge pressure sensor (e.g. MPXV6115V), 0.2..4.6 V

const float COUNTS_PER_N = 21000.0f;     // calibrate: raw counts per newton of compression
const float P_JAMMED_KPA = -60.0f;       // gauge pressure at which the membrane is fully jammed (beta = 0)
const float BETA_T_S = 4.3f;             // without a pressure sensor: eq. (2)'s time constant
const bool HAVE_PRESSURE_SENSOR = true;
const unsigned long SAMPLE_MS = 10;      // 100 Hz
const unsigned long CELL_DEAD_MS = 100;
const unsigned long PUMP_TIMEOUT_MS = 30000;  // vacuum not reached by then: ACTUATOR flag

const uint8_t FLAG_LOAD_CELL = 1, FLAG_ACTUATOR = 4, FLAG_BUSY = 8;

HX711 cell;
long tare_offset = 0;
bool closing = false;
float beta = 1.0f;
unsigned long last_sample_ms = 0, last_cell_ms = 0, action_ms = 0;
long last_raw = 0;
char line[32];
uint8_t line_len = 0;

uint8_t xor_of(const char *s) {
  uint8_t x = 0;
  while (*s) x ^= (uint8_t)*s++;
  return x;
}

void send_line(const char *body) {
  char tail[5];
  snprintf(tail, sizeof tail, "*%02X", xor_of(body));
  Serial.write('$');
  Serial.print(body);
  Serial.println(tail);   // println ends with \r\n; the host strips the \r
}

void set_close(bool close) {
  closing = close;
  action_ms = millis();
  digitalWrite(PIN_VALVE, close ? LOW : HIGH);
  digitalWrite(PIN_PUMP, close ? HIGH : LOW);
}

float measured_beta(float dt_s) {
  if (HAVE_PRESSURE_SENSOR) {
    float v = analogRead(PIN_PRESSURE) * (5.0f / 1023.0f);
    float kpa = (v - 4.6f) / 4.4f * 115.0f;          // MPXV6115V: 4.6 V at 0 kPa, 0.2 V at -115 kPa
    float b = 1.0f - kpa / P_JAMMED_KPA;
    return b < 0 ? 0 : (b > 1 ? 1 : b);
  }
  float target = closing ? 0.0f : 1.0f;               // eq. (2), exact discretisation
  return target + (beta - target) * exp(-dt_s / BETA_T_S);
}

void handle(const char *cmd) {
  if (strcmp(cmd, "C") == 0 || strcmp(cmd, "O") == 0) {
    set_close(cmd[0] == 'C');
    send_line(cmd[0] == 'C' ? "A,C" : "A,O");
  } else if (strcmp(cmd, "T") == 0) {
    if (millis() - last_cell_ms > CELL_DEAD_MS) { send_line("E,T,load cell not ready"); return; }
    long sum = 0;
    for (uint8_t i = 0; i < 10; i++) sum += cell.read();
    tare_offset = sum / 10;
    send_line("A,T");
  } else if (strcmp(cmd, "P") == 0) {
    // keep-alive: nothing to do (the MCU never acts on the host's silence)
  } else {
    send_line("E,?,unknown command");
  }
}

void read_host() {
  while (Serial.available()) {
    char c = Serial.read();
    if (c == '\n' || c == '\r') {
      line[line_len] = 0;
      // "$BODY*HH": check the checksum, then act on BODY
      if (line_len >= 4 && line[0] == '$' && line[line_len - 3] == '*') {
        line[line_len - 3] = 0;
        uint8_t want = (uint8_t)strtol(line + line_len - 2, NULL, 16);
        if (xor_of(line + 1) == want) handle(line + 1);
      }
      line_len = 0;
    } else if (line_len < sizeof line - 1) {
      line[line_len++] = c;
    } else {
      line_len = 0;                                    // over-long: garbage, resync on the next line
    }
  }
}

void setup() {
  pinMode(PIN_PUMP, OUTPUT);
  pinMode(PIN_VALVE, OUTPUT);
  set_close(false);
  Serial.begin(115200);
  cell.begin(PIN_HX711_DOUT, PIN_HX711_SCK);
  last_sample_ms = millis();
}

void loop() {
  read_host();
  if (cell.is_ready()) {
    last_raw = cell.read();
    last_cell_ms = millis();
  }
  unsigned long now = millis();
  if (now - last_sample_ms < SAMPLE_MS) return;
  float dt_s = (now - last_sample_ms) / 1000.0f;
  last_sample_ms = now;
  beta = measured_beta(dt_s);
  uint8_t flags = 0;
  char force[12];
  if (now - last_cell_ms > CELL_DEAD_MS) {
    flags |= FLAG_LOAD_CELL;
    strcpy(force, "nan");
  } else {
    dtostrf((last_raw - tare_offset) / COUNTS_PER_N, 1, 3, force);
  }
  bool done = closing ? beta <= 0.01f : beta >= 0.99f;
  if (!done) flags |= FLAG_BUSY;
  if (!done && now - action_ms > PUMP_TIMEOUT_MS) flags |= FLAG_ACTUATOR;
  char b[8], body[48];
  dtostrf(beta, 1, 3, b);
  snprintf(body, sizeof body, "S,%lu,%s,%s,%d,%d", now, force, b, closing ? 1 : 0, flags);
  send_line(body);
}
