"""Telemetry the simulated PX4 streams on its onboard link: message builders and their schedule.

The default rates are PX4's ``configure_streams_to_default()`` for ``MAVLINK_MODE_ONBOARD``
(shared/reference/px4-mavlink-facts.md §1.5), plus the dialect's UG_GRIPPER_STATUS at 100 Hz in the old
topology only (``AutopilotConfig.gripper = 'autopilot'``; by default the gripper component sends it).
SET_MESSAGE_INTERVAL changes a rate (0 = default, < 0 = stop); REQUEST_MESSAGE builds any message
below once. Every builder converts world ENU / body FLU to PX4's NED / FRD (``aerocommon.frames`` and
:mod:`hil_sim.px4.snapshot`'s fast views) and stamps vehicle time. Latitude and longitude are PX4's map
projection (:func:`aerocommon.geo.map_projection_reproject`, the one the GCS projects with) of the local position around the estimator origin, whose
own position is the projection of the boot point around the configured world origin.

:class:`StreamBuilder` reads the parts it is given (:class:`TelemetrySources`) and queues on an
:class:`~hil_sim.px4.outbox.Outbox`; it never sees the autopilot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from aerocommon.constants import BUNDLED_SIMULATOR_UID2
from aerocommon.frames import enu_to_ned
from aerocommon.geo import map_projection_reproject as reproject
from aerocommon.px4 import Px4Mode
from aerocommon.types import Vec3
from hil_sim.physics.gripper import classify_beta
from hil_sim.px4.autopilot_config import AutopilotConfig
from hil_sim.px4.commander import Commander
from hil_sim.px4.failsafe import Failsafes
from hil_sim.px4.gripper_commands import GripperCommands
from hil_sim.px4.outbox import Outbox
from hil_sim.px4.realism_layer import AutopilotRealism
from hil_sim.px4.snapshot import AutopilotState
from hil_sim.px4.target_streams import attitude_target, estimator_status, position_target_local_ned
from hil_sim.px4.vehicle import Px4Simulation
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["DEFAULT_RATES_HZ", "StreamBuilder", "TelemetrySources"]

DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 100.0,
    "ATTITUDE_QUATERNION": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "ODOMETRY": 30.0,
    "GLOBAL_POSITION_INT": 50.0,
    "ALTITUDE": 10.0,
    "GPS_RAW_INT": 10.0,
    "GPS_GLOBAL_ORIGIN": 1.0,
    "EXTENDED_SYS_STATE": 5.0,
    "SYS_STATUS": 5.0,
    "BATTERY_STATUS": 0.5,
    "HOME_POSITION": 0.5,
    "VFR_HUD": 10.0,
    "ATTITUDE_TARGET": 10.0,
    "POSITION_TARGET_LOCAL_NED": 10.0,
    "ESTIMATOR_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "UG_GRIPPER_STATUS": 100.0,
}


_SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
            | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
            | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
            | mav.MAV_SYS_STATUS_SENSOR_BATTERY | mav.MAV_SYS_STATUS_PREARM_CHECK)

_CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                 | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                 | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED | mav.MAV_PROTOCOL_CAPABILITY_GRIPPER)
_PX4_VERSION = 0x010F00FF  # v1.15.0 release, as PX4 encodes flight_sw_version


@dataclass(frozen=True, slots=True)
class TelemetrySources:
    """What the telemetry reads: the autopilot's parts and the vehicle's sensors, never the autopilot."""

    encoder: mav.MAVLink  # the autopilot's identity (system, component)
    config: AutopilotConfig
    commander: Commander
    realism: AutopilotRealism
    failsafes: Failsafes | None
    gripper_commands: GripperCommands
    state: AutopilotState  # the estimate the streams report, the armed time
    sim: Px4Simulation  # vehicle time, gripper, load cell, thrust
    unix_epoch_s: float  # what vehicle time 0 is on SYSTEM_TIME


class StreamBuilder:
    """Builds telemetry messages and queues the streams that are due (see the module docstring).

    Args:
        src: what the builders read.
        out: where due streams are queued (as stream emissions).
        overrides_hz: per-message rate overrides (``AutopilotConfig.stream_rates_hz``).
    """

    def __init__(self, src: TelemetrySources, out: Outbox, overrides_hz: dict[str, float]) -> None:
        self._mav, self._config, self._commander = src.encoder, src.config, src.commander
        self._realism, self._failsafes, self._gripper_commands = src.realism, src.failsafes, src.gripper_commands
        self._state, self._sim, self._unix_epoch_s = src.state, src.sim, src.unix_epoch_s
        self._out = out
        o = self._realism.local_origin_m  # the estimator origin, fixed at boot
        self._origin_m = o
        self._origin_deg = reproject(self._config.origin_lat_deg, self._config.origin_lon_deg, o[1], o[0])
        by_name: dict[str, Callable[[], MAVLinkMessage]] = {
            "HEARTBEAT": self._heartbeat, "ATTITUDE": self._attitude, "ATTITUDE_QUATERNION": self._attitude_quaternion,
            "LOCAL_POSITION_NED": self._local_position_ned, "ODOMETRY": self._odometry,
            "GLOBAL_POSITION_INT": self._global_position_int, "ALTITUDE": self._altitude,
            "GPS_RAW_INT": self._gps_raw_int, "GPS_GLOBAL_ORIGIN": self._gps_global_origin,
            "EXTENDED_SYS_STATE": self._extended_sys_state, "SYS_STATUS": self._sys_status,
            "BATTERY_STATUS": self._battery_status, "HOME_POSITION": self._home_position, "VFR_HUD": self._vfr_hud,
            "SYSTEM_TIME": self._system_time, "UG_GRIPPER_STATUS": self._ug_gripper_status,
            "AUTOPILOT_VERSION": self._autopilot_version,
            "ATTITUDE_TARGET": lambda: attitude_target(self._mav, self._ms(), self._sim.flight),
            "POSITION_TARGET_LOCAL_NED": lambda: position_target_local_ned(self._mav, self._ms(), self._sim.flight, o),
            "ESTIMATOR_STATUS": lambda: estimator_status(self._mav, self._us(), self._realism.estimator),
        }
        self._builders: dict[int, Callable[[], MAVLinkMessage]] = {
            _msg_id(name): build for name, build in by_name.items()}
        unknown = set(overrides_hz) - set(DEFAULT_RATES_HZ)
        if unknown:
            msg = f"stream_rates_hz: unknown message(s) {sorted(unknown)} (known: {sorted(DEFAULT_RATES_HZ)})"
            raise ValueError(msg)
        self._default: dict[int, float] = {
            _msg_id(n): overrides_hz.get(n, hz) for n, hz in DEFAULT_RATES_HZ.items()
        }
        if self._config.gripper != "autopilot":  # a stock PX4 knows no gripper dialect
            self._default.pop(mav.MAVLINK_MSG_ID_UG_GRIPPER_STATUS, None)
            self._builders.pop(mav.MAVLINK_MSG_ID_UG_GRIPPER_STATUS, None)
        self.interval_s: dict[int, float] = {i: 1.0 / hz for i, hz in self._default.items() if hz > 0.0}
        self._next_s: dict[int, float] = dict.fromkeys(self.interval_s, 0.0)

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL: 0 = default rate, < 0 = stop; False for a message we cannot send."""
        if msg_id not in self._default or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            self.interval_s.pop(msg_id, None)
            return True
        hz = self._default[msg_id] if interval_us == 0 else 1e6 / interval_us
        if hz <= 0.0:
            self.interval_s.pop(msg_id, None)
            return True
        self.interval_s[msg_id] = 1.0 / hz
        self._next_s[msg_id] = self._sim.t_s
        return True

    def build(self, msg_id: int) -> MAVLinkMessage | None:
        """One message of type ``msg_id`` now, or None if we do not produce it."""
        build = self._builders.get(msg_id)
        return build() if build is not None else None

    def tick(self, t_s: float) -> None:
        """Queue every stream that is due at ``t_s``; a late stream is not sent twice (no bursts)."""
        nxt = self._next_s
        for msg_id, period in self.interval_s.items():
            due = nxt.get(msg_id, 0.0)
            if t_s + 1e-9 >= due:
                self._out.send(self._builders[msg_id](), stream=True)  # the link's rate limiter may decimate it
                due += period
                nxt[msg_id] = due if due > t_s else t_s + period

    # ---- builders -------------------------------------------------------------------------

    def _ms(self) -> int:
        return round(self._sim.t_s * 1000.0)

    def _us(self) -> int:
        return round(self._sim.t_s * 1e6)

    def geodetic_deg(self, pos_m: Vec3) -> tuple[float, float]:
        """(lat, lon) [deg] of a world ENU position: PX4's projection of it relative to the estimator origin."""
        o, (lat0, lon0) = self._origin_m, self._origin_deg
        return reproject(lat0, lon0, pos_m[1] - o[1], pos_m[0] - o[0])

    def _geodetic(self, pos_m: Vec3) -> tuple[int, int, int]:
        lat, lon = self.geodetic_deg(pos_m)
        return round(lat * 1e7), round(lon * 1e7), round((self._config.origin_alt_m + pos_m[2]) * 1000.0)

    def _heartbeat(self) -> MAVLinkMessage:
        c = self._commander
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if c.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        if c.mode.main_mode in (4, 6, 3):  # auto, offboard and position control run the full cascade
            base |= mav.MAV_MODE_FLAG_STABILIZE_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if c.mode.main_mode == 4:
            base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        status = mav.MAV_STATE_STANDBY
        if c.armed:
            status = mav.MAV_STATE_CRITICAL if c.failsafe else mav.MAV_STATE_ACTIVE
        return self._mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, base, c.mode.custom_mode, status, 3)

    def _attitude(self) -> MAVLinkMessage:
        s = self._state.estimate
        roll, pitch, yaw = s.euler_ned_rad
        r = s.rates_frd_rad_s
        return self._mav.attitude_encode(self._ms(), roll, pitch, yaw, r[0], r[1], r[2])

    def _attitude_quaternion(self) -> MAVLinkMessage:
        s = self._state.estimate
        q = s.q_ned_frd
        r = s.rates_frd_rad_s
        return self._mav.attitude_quaternion_encode(self._ms(), q[0], q[1], q[2], q[3], r[0], r[1], r[2])

    def _local_position_ned(self) -> MAVLinkMessage:
        s = self._state.estimate
        o = self._realism.local_origin_m  # PX4: relative to the estimator origin (boot position)
        p, v = s.position_ned_m, s.velocity_ned_m_s
        return self._mav.local_position_ned_encode(self._ms(), p[0] - o[1], p[1] - o[0], p[2] + o[2],
                                                     v[0], v[1], v[2])

    def _odometry(self) -> MAVLinkMessage:
        """PX4's ODOMETRY stream: the local pose (LOCAL_NED), the velocity in body FRD, and the estimator's
        reset counter (a position reset, `sim.realism.estimator.resets`, increments it)."""
        s = self._state.estimate
        o = self._realism.local_origin_m
        p, v, q = s.position_ned_m, s.velocity_ned_m_s, s.q_ned_frd
        w, x, y, z = q  # v_body = R(q)^T v_ned
        vb = (
            (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y + w * z) * v[1] + 2 * (x * z - w * y) * v[2],
            2 * (x * y - w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z + w * x) * v[2],
            2 * (x * z + w * y) * v[0] + 2 * (y * z - w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
        )
        r = s.rates_frd_rad_s
        est = self._realism.estimator
        unknown = [math.nan] + [0.0] * 20
        return self._mav.odometry_encode(
            self._us(), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, p[0] - o[1], p[1] - o[0], p[2] + o[2],
            q, vb[0], vb[1], vb[2], r[0], r[1], r[2], unknown, unknown,
            est.reset_counter if est is not None else 0, mav.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100)

    def _global_position_int(self) -> MAVLinkMessage:
        s = self._state.estimate
        lat, lon, alt = self._geodetic(s.position_m)
        rel = round((s.position_m[2] - self._commander.home_m[2]) * 1000.0)
        v = s.velocity_ned_m_s
        hdg = round(math.degrees(math.pi / 2.0 - s.yaw_enu_rad) * 100.0) % 36000
        return self._mav.global_position_int_encode(
            self._ms(), lat, lon, alt, rel, round(v[0] * 100), round(v[1] * 100), round(v[2] * 100), hdg)

    def _altitude(self) -> MAVLinkMessage:
        s = self._state.estimate
        amsl = self._config.origin_alt_m + s.position_m[2]
        rel = s.position_m[2] - self._commander.home_m[2]
        local = s.position_m[2] - self._realism.local_origin_m[2]
        return self._mav.altitude_encode(self._us(), amsl, amsl, local, rel, float("nan"), float("nan"))

    def _gps_raw_int(self) -> MAVLinkMessage:
        s = self._state.estimate
        lat, lon, alt = self._geodetic(s.position_m)
        vel = round(math.hypot(s.velocity_m_s[0], s.velocity_m_s[1]) * 100)
        return self._mav.gps_raw_int_encode(self._us(), mav.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120, vel, 65535, 12)

    def _gps_global_origin(self) -> MAVLinkMessage:
        lat, lon, alt = self._geodetic(self._realism.local_origin_m)
        return self._mav.gps_global_origin_encode(lat, lon, alt, self._us())

    def _extended_sys_state(self) -> MAVLinkMessage:
        c, s = self._commander, self._state.estimate
        landed = mav.MAV_LANDED_STATE_ON_GROUND if (s.landed or not c.armed) else mav.MAV_LANDED_STATE_IN_AIR
        if landed == mav.MAV_LANDED_STATE_IN_AIR and c.mode is Px4Mode.AUTO_TAKEOFF:
            landed = mav.MAV_LANDED_STATE_TAKEOFF
        elif landed == mav.MAV_LANDED_STATE_IN_AIR and c.mode is Px4Mode.AUTO_LAND:
            landed = mav.MAV_LANDED_STATE_LANDING
        return self._mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_UNDEFINED, landed)

    def _battery(self) -> tuple[int, int, int]:
        """(voltage mV, current cA, remaining %) from a linear drain over armed time."""
        frac = max(0.0, 1.0 - self._state.armed_time_s / self._config.battery_capacity_s)
        volts = 4 * (3.5 + 0.7 * frac)  # a 4S pack from 16.8 V full to 14.0 V empty
        current = 1500 if self._commander.armed else 50
        return int(volts * 1000), current, round(frac * 100)

    def _sys_status(self) -> MAVLinkMessage:
        mv, ca, pct = self._battery()
        sensors = _SENSORS
        fs = self._failsafes
        if fs is not None and fs.rc_present(self._sim.t_s):  # sim.realism.pilot: RC (or joystick) as PX4 reports it
            sensors |= mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
        return self._mav.sys_status_encode(sensors, sensors, sensors, 250, mv, ca, pct, 0, 0, 0, 0, 0, 0)

    def _battery_status(self) -> MAVLinkMessage:
        mv, ca, pct = self._battery()
        cells = [mv // 4] * 4 + [65535] * 6
        return self._mav.battery_status_encode(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 2500,
                                                 cells, ca, -1, -1, pct)

    def _home_position(self) -> MAVLinkMessage:
        home = self._commander.home_m
        lat, lon, alt = self._geodetic(home)
        o = self._realism.local_origin_m
        n = enu_to_ned((home[0] - o[0], home[1] - o[1], home[2] - o[2]))
        return self._mav.home_position_encode(lat, lon, alt, n[0], n[1], n[2], [1.0, 0.0, 0.0, 0.0],
                                                0.0, 0.0, 0.0, self._us())

    def _vfr_hud(self) -> MAVLinkMessage:
        s = self._state.estimate
        gs = math.hypot(s.velocity_m_s[0], s.velocity_m_s[1])
        hdg = round(math.degrees(math.pi / 2.0 - s.yaw_enu_rad)) % 360
        thr = int(round(100 * float(self._sim.flight.thrust_norm)))
        return self._mav.vfr_hud_encode(gs, gs, hdg, thr, self._config.origin_alt_m + s.position_m[2], s.velocity_m_s[2])

    def _system_time(self) -> MAVLinkMessage:
        return self._mav.system_time_encode(int((self._unix_epoch_s + self._sim.t_s) * 1e6), self._ms())

    def _ug_gripper_status(self) -> MAVLinkMessage:
        sim = self._sim
        g = sim.gripper
        force = float(sim.load_cell_n())
        # What the gripper itself knows (realism.gripper): its own beta model, load-cell "attached".
        beta, attached = self._realism.gripper_wire(force, float(g.beta), bool(sim.payload_attached))
        # Mass estimate from the hanging weight (tension reads negative); the GCS refines it in flight.
        mass = max(0.0, -force / self._sim.config.physics.gravity_m_s2) if attached else 0.0
        return self._mav.ug_gripper_status_encode(
            round(sim.load_cell_sample_t_s * 1e6), force, beta, mass,
            int(classify_beta(beta, g.params)), int(attached), self._gripper_commands.last_action)

    def _autopilot_version(self) -> MAVLinkMessage:
        return self._mav.autopilot_version_encode(
            _CAPABILITIES, _PX4_VERSION, _PX4_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 1,
            list(BUNDLED_SIMULATOR_UID2))  # uid2: "I am the bundled simulator" (aerocommon.constants)


def _msg_id(name: str) -> int:
    """MAVLINK_MSG_ID_<name> of the dialect."""
    msg_id = getattr(mav, f"MAVLINK_MSG_ID_{name}")
    assert isinstance(msg_id, int)
    return msg_id
