<?xml version="1.0"?>
<!--
  aerograsp jamming-gripper dialect (universal jamming gripper, UG).

  Message-id block: 53200-53209 is reserved for this dialect. No dialect shipped in
  pymavlink's all.xml (ardupilotmega, ASLUAV, common, development, icarous, minimal,
  standard, test, ualberta, uAvionix, loweheiser, storm32, AVSSUAS, cubepilot,
  csAirLink) uses any id between 52002 and 59999; 53200 sits well inside that gap and
  needs MAVLink 2 (ids > 255). Used so far: 53200 UG_GRIPPER_STATUS, 53201 UG_GRIPPER_COMMAND,
  53202 UG_SIM_LOCKSTEP (bundled simulator only; real autopilots never see it).

  Units: SI. Force is the load-cell reading between membrane and airframe, compression
  positive; after lift-off a payload's weight reads negative (0.2 kg -> about -1.96 N).
  beta is the normalised free volume of the membrane (paper eq. (1)-(2)):
  1 = open/fluidized, 0 = closed/jammed. The state is beta classified by eq. (3).

  Build for C (PX4, QGroundControl): see docs/mavlink_dialect.md.
-->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>53</dialect>
  <enums>
    <enum name="UG_GRIPPER_STATE">
      <description>Jamming state of the membrane, beta classified as in eq. (3).</description>
      <entry value="0" name="UG_GRIPPER_STATE_OPEN">
        <description>Fluidized: beta at or above the open threshold. The membrane is soft and conforms to the payload.</description>
      </entry>
      <entry value="1" name="UG_GRIPPER_STATE_TRANSITION">
        <description>Between the thresholds: the membrane is jamming or fluidizing.</description>
      </entry>
      <entry value="2" name="UG_GRIPPER_STATE_CLOSED">
        <description>Jammed: beta at or below the closed threshold. The membrane is rigid and holds what it encloses.</description>
      </entry>
    </enum>
    <enum name="UG_GRIPPER_ACTION">
      <description>What a UG_GRIPPER_COMMAND asks of the gripper.</description>
      <entry value="1" name="UG_GRIPPER_ACTION_CLOSE">
        <description>Jam the membrane (evacuate it): grasp.</description>
      </entry>
      <entry value="2" name="UG_GRIPPER_ACTION_OPEN">
        <description>Fluidize the membrane (vent it): release.</description>
      </entry>
      <entry value="3" name="UG_GRIPPER_ACTION_TARE">
        <description>Zero the load cell at the present reading.</description>
      </entry>
    </enum>
    <enum name="UG_GRIPPER_FLAGS" bitmask="true">
      <description>Health of the gripper's hardware, reported in UG_GRIPPER_STATUS.flags. Any fault makes the readings it affects NaN: a dead sensor never reads as a plausible value.</description>
      <entry value="1" name="UG_GRIPPER_FLAGS_LOAD_CELL_FAULT">
        <description>The load cell gives no valid reading (HX711 not ready, saturated, or unplugged): force is NaN.</description>
      </entry>
      <entry value="2" name="UG_GRIPPER_FLAGS_CONTROLLER_LOST">
        <description>The gripper node hears nothing valid from its microcontroller: force, beta and payload_mass are NaN, state is the last one known and commands are refused.</description>
      </entry>
      <entry value="4" name="UG_GRIPPER_FLAGS_ACTUATOR_FAULT">
        <description>Pump or valve did not reach the commanded state (vacuum not building, or not venting) in time.</description>
      </entry>
      <entry value="8" name="UG_GRIPPER_FLAGS_BUSY">
        <description>An action is in progress (jamming, venting or taring).</description>
      </entry>
      <entry value="16" name="UG_GRIPPER_FLAGS_SIMULATED">
        <description>The readings come from a model (virtual backend or bundled simulator), not from hardware.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="53200" name="UG_GRIPPER_STATUS">
      <description>Jamming-gripper status, sent at 100 Hz by the gripper component (see docs/mavlink_dialect.md; the bundled simulator's old topology sends it from the autopilot).</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot).</field>
      <field type="float" name="force" units="N">Load-cell force between membrane and airframe, compression positive, tare applied.</field>
      <field type="float" name="beta">Normalised free volume of the membrane, 0 (jammed) .. 1 (fluidized).</field>
      <field type="float" name="payload_mass" units="kg">Estimated mass of the attached payload; 0 when none is attached, NaN when unknown.</field>
      <field type="uint8_t" name="state" enum="UG_GRIPPER_STATE">Membrane state per eq. (3).</field>
      <field type="uint8_t" name="payload_attached">1 when a payload is held, 0 otherwise.</field>
      <field type="uint8_t" name="last_action" enum="UG_GRIPPER_ACTION">The last action commanded (0 before any).</field>
      <extensions/>
      <field type="uint8_t" name="flags" enum="UG_GRIPPER_FLAGS" display="bitmask">Hardware health and activity (UG_GRIPPER_FLAGS); 0 = healthy and idle. Senders without it (MAVLink 2 extension) read as 0.</field>
    </message>
    <message id="53201" name="UG_GRIPPER_COMMAND">
      <description>Command the jamming gripper. The gripper answers with COMMAND_ACK (command = 53201, this message's id: IN_PROGRESS, then ACCEPTED or FAILED; DENIED or UNSUPPORTED at once when it cannot act) and through UG_GRIPPER_STATUS.last_action.</description>
      <field type="uint8_t" name="target_system">System ID</field>
      <field type="uint8_t" name="target_component">Component ID</field>
      <field type="uint8_t" name="action" enum="UG_GRIPPER_ACTION">What to do.</field>
    </message>
    <message id="53202" name="UG_SIM_LOCKSTEP">
      <description>Bundled simulator only. GCS to simulator: a grant to advance vehicle time up to time_usec; a simulator that received a grant runs in lockstep (it stops at the granted time and waits) until it receives time_usec = 0, which returns it to its real-time clock. Simulator to GCS: sent after every message for vehicle time up to time_usec has been sent, as the acknowledgement of a grant; camera_frames counts the camera frames sent on the camera stream so far, so the GCS can wait for them.</description>
      <field type="uint8_t" name="target_system">System ID</field>
      <field type="uint8_t" name="target_component">Component ID</field>
      <field type="uint64_t" name="time_usec" units="us">Granted (GCS to simulator) or reached (simulator to GCS) vehicle time since boot; 0 releases lockstep.</field>
      <field type="uint32_t" name="camera_frames">Simulator to GCS: camera frames sent so far. GCS to simulator: 0.</field>
    </message>
  </messages>
</mavlink>
