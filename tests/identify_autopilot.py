"""A small PX4-like vehicle on real UDP (127.0.0.1) for `aerograsp identify`'s fast tests.

`FlyingAutopilot` answers what identify asks (parameters, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE
AUTOPILOT_VERSION with or without the bundled simulator's uid2 marker, DO_SET_MODE, ARM, NAV_LAND),
sends HEARTBEAT (2 Hz, and at once on a mode change), LOCAL_POSITION_NED and ATTITUDE (50 Hz), SYS_STATUS,
ESTIMATOR_STATUS and RC_CHANNELS (5 Hz), and flies a first-order plant (tau 0.25 s) on the body-velocity
setpoints while armed in OFFBOARD; in AUTO_LAND it descends and disarms on the ground. It records every
message it receives with the loop time (`received`), so a test can say what the GCS sent after an event.
Scripts: `takeover_after_s` (seconds after arming: the pilot flips RC channel 5 and the mode goes to POSCTL),
`takeover_on_offboard` (the same the moment OFFBOARD is entered, before the GCS can arm),
`silent_after_s` (seconds after arming: the vehicle sends nothing more, a lost link; it still records).
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any

from aerocommon.constants import BUNDLED_SIMULATOR_UID2
from aerocommon.px4 import Px4Mode
from gcs.link import MavConnection, UdpTransport, open_transport
from mavlink_dialect.codec import dialect

__all__ = ["EST_OK", "SAFE_PARAMS", "FlyingAutopilot", "flying_autopilot"]

EST_OK = (dialect.ESTIMATOR_ATTITUDE | dialect.ESTIMATOR_VELOCITY_HORIZ | dialect.ESTIMATOR_VELOCITY_VERT
          | dialect.ESTIMATOR_POS_HORIZ_REL | dialect.ESTIMATOR_POS_VERT_ABS)
SAFE_PARAMS = {"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 5.0, "NAV_DLL_ACT": 2.0, "NAV_RCL_ACT": 2.0}
_TAU_S = 0.25
_GYRO_ACC = dialect.MAV_SYS_STATUS_SENSOR_3D_GYRO | dialect.MAV_SYS_STATUS_SENSOR_3D_ACCEL


@dataclass
class FlyingAutopilot:
    conn: MavConnection
    params: dict[str, float] = field(default_factory=lambda: dict(SAFE_PARAMS))
    estimator_flags: int = EST_OK
    simulator_marker: bool = False
    takeover_after_s: float | None = None
    takeover_on_offboard: bool = False  # the pilot switches to POSCTL the moment OFFBOARD is entered (before ARM)
    silent_after_s: float | None = None
    mode: Px4Mode = Px4Mode.POSCTL
    armed: bool = False
    received: list[tuple[float, Any]] = field(default_factory=list)
    events: dict[str, float] = field(default_factory=dict)  # "armed", "offboard", "takeover", "silent", "landed"
    pos_ned: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel_ned: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw_rate: float = 0.0
    cmd: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # body FRD velocity, yaw rate (NED)
    rc5_us: int = 1000
    t0: float = 0.0

    # -- what the GCS sent -----------------------------------------------------------------------
    def sent_after(self, t_s: float, kind: str) -> list[Any]:
        return [m for t, m in self.received if t > t_s and m.get_type() == kind]

    def commands(self) -> list[int]:
        return [int(m.command) for _, m in self.received if m.get_type() == "COMMAND_LONG"]

    # -- the wire --------------------------------------------------------------------------------
    @property
    def silent(self) -> bool:
        return "silent" in self.events

    def _send(self, msg: Any) -> None:  # noqa: ANN401 - any dialect message
        if not self.silent:
            self.conn.send(msg)

    def _ms(self) -> int:
        return int((asyncio.get_running_loop().time() - self.t0) * 1000)

    def heartbeat(self) -> None:
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (dialect.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self._send(self.conn.mav.heartbeat_encode(dialect.MAV_TYPE_HEXAROTOR, dialect.MAV_AUTOPILOT_PX4, base,
                                                  self.mode.custom_mode, dialect.MAV_STATE_STANDBY))

    def _set_mode(self, mode: Px4Mode) -> None:
        if mode is not self.mode:
            self.mode = mode
            if mode is Px4Mode.OFFBOARD:
                self.events.setdefault("offboard", asyncio.get_running_loop().time())
            self.heartbeat()
            if mode is Px4Mode.OFFBOARD and self.takeover_on_offboard:
                self._take_over(asyncio.get_running_loop().time())

    def _take_over(self, now: float) -> None:
        self.events["takeover"] = now
        self.rc5_us = 2000  # the pilot's mode switch...
        self._rc()
        self._set_mode(Px4Mode.POSCTL)  # ...and the mode it selects, on an immediate HEARTBEAT

    def on_message(self, m: Any) -> None:  # noqa: ANN401 - any dialect message
        now = asyncio.get_running_loop().time()
        self.received.append((now, m))  # still heard when silent: a lost downlink, and what the GCS sent
        if self.silent:
            return
        t = m.get_type()
        if t == "COMMAND_LONG":
            self._command(m)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            self.cmd = (float(m.vx), float(m.vy), float(m.vz), float(m.yaw_rate))
        elif t == "PARAM_REQUEST_READ" and m.param_id in self.params:
            self._send(self.conn.mav.param_value_encode(m.param_id.encode(), self.params[m.param_id],
                                                        dialect.MAV_PARAM_TYPE_REAL32, len(self.params), 0))

    def _command(self, m: Any) -> None:  # noqa: ANN401
        result = dialect.MAV_RESULT_ACCEPTED
        version = False
        if m.command == dialect.MAV_CMD_DO_SET_MODE:
            mode = Px4Mode.from_main_sub(int(m.param2), int(m.param3))
            if mode is None:
                result = dialect.MAV_RESULT_DENIED
            else:
                self._set_mode(mode)
        elif m.command == dialect.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = m.param1 == 1
            if self.armed:
                self.events.setdefault("armed", asyncio.get_running_loop().time())
            self.heartbeat()
        elif m.command == dialect.MAV_CMD_NAV_LAND:
            self._set_mode(Px4Mode.AUTO_LAND)
        elif m.command == dialect.MAV_CMD_REQUEST_MESSAGE:
            version = int(m.param1) == dialect.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            result = dialect.MAV_RESULT_ACCEPTED if version else dialect.MAV_RESULT_UNSUPPORTED
        self._send(self.conn.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        if version:
            uid2 = list(BUNDLED_SIMULATOR_UID2) if self.simulator_marker else [0] * 18
            self._send(self.conn.mav.autopilot_version_encode(0, 0x010F00FF, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                              0x26AC, 0x0011, 7, uid2))

    # -- the vehicle -----------------------------------------------------------------------------
    def _script(self, now: float) -> None:
        armed_t = self.events.get("armed")
        if armed_t is None:
            return
        if self.takeover_after_s is not None and "takeover" not in self.events and now - armed_t >= self.takeover_after_s:
            self._take_over(now)
        if self.silent_after_s is not None and not self.silent and now - armed_t >= self.silent_after_s:
            self.events["silent"] = now

    def _step(self, dt: float) -> None:
        if self.armed and self.mode is Px4Mode.OFFBOARD:
            target = self.cmd[:3]
            self.yaw_rate += (self.cmd[3] - self.yaw_rate) * dt / _TAU_S
        elif self.armed and self.mode is Px4Mode.AUTO_LAND:
            target, self.yaw_rate = (0.0, 0.0, 0.7), 0.0
        else:  # POSCTL with centred sticks, or on the ground: hold
            target, self.yaw_rate = (0.0, 0.0, 0.0), 0.0
        for i in range(3):
            self.vel_ned[i] += (target[i] - self.vel_ned[i]) * dt / _TAU_S
            self.pos_ned[i] += self.vel_ned[i] * dt
        if self.pos_ned[2] >= 0.0:  # the ground
            self.pos_ned[2], self.vel_ned[2] = 0.0, min(self.vel_ned[2], 0.0)
            if self.armed and self.mode is Px4Mode.AUTO_LAND:
                self.armed = False
                self.events["landed"] = asyncio.get_running_loop().time()
                self.heartbeat()

    def _telemetry(self, k: int) -> None:
        ms, mav = self._ms(), self.conn.mav
        p, v = self.pos_ned, self.vel_ned
        self._send(mav.local_position_ned_encode(ms, p[0], p[1], p[2], v[0], v[1], v[2]))
        self._send(mav.attitude_encode(ms, 0.0, 0.0, 0.0, 0.0, 0.0, self.yaw_rate))
        if k % 10 == 0:
            self._send(mav.sys_status_encode(_GYRO_ACC, _GYRO_ACC, _GYRO_ACC, 250, 15800, 150, 80, 0, 0, 0, 0, 0, 0))
            self._send(mav.estimator_status_encode(ms * 1000, self.estimator_flags, 0, 0, 0, 0, 0, 0, 0, 0))
            self._rc()
        if k % 25 == 0:
            self.heartbeat()

    def _rc(self) -> None:
        chans = [1500, 1500, 1000, 1500, self.rc5_us, 1000, 1000, 1000] + [0] * 10
        self._send(self.conn.mav.rc_channels_encode(self._ms(), 8, *chans, 200))

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        self.t0 = loop.time()
        k, dt = 0, 0.02
        while True:
            now = loop.time()
            self._script(now)
            self._step(dt)
            self._telemetry(k)
            k += 1
            await asyncio.sleep(dt)


@contextlib.asynccontextmanager
async def flying_autopilot(**kw: Any) -> AsyncIterator[tuple[FlyingAutopilot, str]]:  # noqa: ANN401
    """The vehicle on an ephemeral 127.0.0.1 port, and the `--connect` URL identify should use."""
    gcs_side = await open_transport("udpin:127.0.0.1:0")  # reserve a port for the GCS, then free it
    port = gcs_side.local_address[1]
    await gcs_side.aclose()
    ap_t = await UdpTransport.open(local=("127.0.0.1", 0), remote=("127.0.0.1", port))
    conn = MavConnection(ap_t, system_id=1, component_id=1, heartbeat_rate_hz=None)
    ap = FlyingAutopilot(conn, **kw)
    conn.add_listener(ap.on_message)
    async with conn:
        task = asyncio.create_task(ap.run())
        try:
            yield ap, f"udpin:127.0.0.1:{port}"
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

