"""Telemetry the simulated PX4 streams on its onboard link: message builders and their schedule.

The default rates are PX4's ``configure_streams_to_default()`` for ``MAVLINK_MODE_ONBOARD``
(shared/reference/px4-mavlink-facts.md §1.5), plus the dialect's UG_GRIPPER_STATUS at 100 Hz.
SET_MESSAGE_INTERVAL changes a rate (0 = default, < 0 = stop); REQUEST_MESSAGE builds any message
below once. Every builder converts world ENU / body FLU to PX4's NED / FRD through ``aerocommon.frames`` and
stamps vehicle time. The geodetic position is a flat-earth (local tangent plane) projection of the
ENU position around the configured origin, ample for a flight of a few hundred metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

from aerocommon.frames import enu_to_ned
from aerocommon.px4 import Px4Mode
from aerocommon.types import Vec3
from hil_sim.physics.gripper import classify_beta
from mavlink_dialect import jamming_gripper as mav

if TYPE_CHECKING:
    from hil_sim.px4.autopilot import Autopilot

__all__ = ["DEFAULT_RATES_HZ", "StreamBuilder", "VehicleSnapshot", "euler_fast", "q_enu_flu_to_ned_frd_fast",
           "snapshot_of"]

_EARTH_RADIUS_M = 6_378_137.0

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
    "SYSTEM_TIME": 1.0,
    "UG_GRIPPER_STATUS": 100.0,
}


@dataclass(frozen=True)
class VehicleSnapshot:
    """The vehicle state every builder of one tick reads (ENU / FLU, vehicle time).

    The NED/FRD views are computed once per snapshot, on first use (several streams share them).
    """

    t_s: float
    position_m: Vec3
    velocity_m_s: Vec3
    q_wxyz: tuple[float, float, float, float]
    rates_flu_rad_s: Vec3
    yaw_enu_rad: float
    tilt_rad: float
    landed: bool

    @cached_property
    def q_ned_frd(self) -> tuple[float, float, float, float]:
        return q_enu_flu_to_ned_frd_fast(self.q_wxyz)

    @cached_property
    def euler_ned_rad(self) -> Vec3:
        return euler_fast(self.q_ned_frd)

    @cached_property
    def rates_frd_rad_s(self) -> Vec3:
        p, q, r = self.rates_flu_rad_s
        return (p, -q, -r)

    @cached_property
    def position_ned_m(self) -> Vec3:
        e, n, u = self.position_m
        return (n, e, -u)

    @cached_property
    def velocity_ned_m_s(self) -> Vec3:
        e, n, u = self.velocity_m_s
        return (n, e, -u)


# Pure-Python versions of aerocommon.frames' conversions for the 100 Hz telemetry path (numpy's overhead
# on 4-vectors cost ~0.1 ms per call); tests/test_sim_mavlink_units.py checks them against aerocommon.frames.
_S = math.sqrt(0.5)


def q_enu_flu_to_ned_frd_fast(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Same as aerocommon.frames.quat_enu_flu_to_ned_frd: q_NED_ENU * q * q_FLU_FRD, w >= 0."""
    w, x, y, z = q
    # q_NED_ENU = (0, s, s, 0); a * q:
    aw, ax, ay, az = _S * (-x - y), _S * (w + z), _S * (w - z), _S * (y - x)
    # (a) * q_FLU_FRD with q_FLU_FRD = (0, 1, 0, 0):
    rw, rx, ry, rz = -ax, aw, az, -ay
    n = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    if rw < 0.0:
        n = -n
    return (rw / n, rx / n, ry / n, rz / n)


def euler_fast(q: tuple[float, float, float, float]) -> Vec3:
    """Same as aerocommon.frames.euler_from_quat (intrinsic Z-Y-X roll, pitch, yaw) for a unit quaternion."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def snapshot_of(sim: Any) -> VehicleSnapshot:
    """Read the simulation's truth into a snapshot (the land detector is the flight stack's)."""
    tr = sim.truth()
    w, x, y, z = tr.q_wxyz
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
    return VehicleSnapshot(float(sim.t_s), tr.position_m, tr.velocity_m_s, tr.q_wxyz, tr.rates_flu_rad_s,
                           yaw, tilt, bool(tr.landed))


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


class StreamBuilder:
    """Builds telemetry messages for an :class:`~hil_sim.px4.autopilot.Autopilot` and schedules streams."""

    def __init__(self, ap: Autopilot, overrides_hz: dict[str, float]) -> None:
        self.ap = ap
        self._builders: dict[int, tuple[str, Callable[[], Any]]] = {}
        for name in DEFAULT_RATES_HZ:
            self._builders[getattr(mav, f"MAVLINK_MSG_ID_{name}")] = (name, getattr(self, f"_{name.lower()}"))
        self._builders[mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION] = ("AUTOPILOT_VERSION", self._autopilot_version)
        unknown = set(overrides_hz) - set(DEFAULT_RATES_HZ)
        if unknown:
            msg = f"stream_rates_hz: unknown message(s) {sorted(unknown)} (known: {sorted(DEFAULT_RATES_HZ)})"
            raise ValueError(msg)
        self._default: dict[int, float] = {
            getattr(mav, f"MAVLINK_MSG_ID_{n}"): overrides_hz.get(n, hz) for n, hz in DEFAULT_RATES_HZ.items()
        }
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
        self._next_s[msg_id] = self.ap.t_s
        return True

    def build(self, msg_id: int) -> Any | None:
        """One message of type ``msg_id`` now, or None if we do not produce it."""
        entry = self._builders.get(msg_id)
        return entry[1]() if entry else None

    def tick(self, t_s: float) -> None:
        """Queue every stream that is due at ``t_s``; a late stream is not sent twice (no bursts)."""
        nxt = self._next_s
        for msg_id, period in self.interval_s.items():
            due = nxt.get(msg_id, 0.0)
            if t_s + 1e-9 >= due:
                m = self._builders[msg_id][1]()
                m._ug_stream = True  # a stream emission: the link's rate limiter may decimate it
                self.ap.send(m)
                due += period
                nxt[msg_id] = due if due > t_s else t_s + period

    # ---- builders -------------------------------------------------------------------------

    def _ms(self) -> int:
        return round(self.ap.t_s * 1000.0)

    def _us(self) -> int:
        return round(self.ap.t_s * 1e6)

    def _geodetic(self, pos_m: Vec3) -> tuple[int, int, int]:
        cfg = self.ap.config
        lat = cfg.origin_lat_deg + math.degrees(pos_m[1] / _EARTH_RADIUS_M)
        lon = cfg.origin_lon_deg + math.degrees(pos_m[0] / (_EARTH_RADIUS_M * math.cos(math.radians(cfg.origin_lat_deg))))
        return round(lat * 1e7), round(lon * 1e7), round((cfg.origin_alt_m + pos_m[2]) * 1000.0)

    def _heartbeat(self) -> Any:
        c = self.ap.commander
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
        return self.ap.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, base, c.mode.custom_mode, status, 3)

    def _attitude(self) -> Any:
        s = self.ap.snapshot
        roll, pitch, yaw = s.euler_ned_rad
        r = s.rates_frd_rad_s
        return self.ap.mav.attitude_encode(self._ms(), roll, pitch, yaw, r[0], r[1], r[2])

    def _attitude_quaternion(self) -> Any:
        s = self.ap.snapshot
        q = s.q_ned_frd
        r = s.rates_frd_rad_s
        return self.ap.mav.attitude_quaternion_encode(self._ms(), q[0], q[1], q[2], q[3], r[0], r[1], r[2])

    def _local_position_ned(self) -> Any:
        s = self.ap.snapshot
        o = self.ap.realism.local_origin_m  # PX4: relative to the estimator origin (boot position)
        p, v = s.position_ned_m, s.velocity_ned_m_s
        return self.ap.mav.local_position_ned_encode(self._ms(), p[0] - o[1], p[1] - o[0], p[2] + o[2],
                                                     v[0], v[1], v[2])

    def _odometry(self) -> Any:
        """PX4's ODOMETRY stream: the local pose (LOCAL_NED), the velocity in body FRD, and the estimator's
        reset counter (a position reset, `sim.realism.estimator.resets`, increments it)."""
        s = self.ap.snapshot
        o = self.ap.realism.local_origin_m
        p, v, q = s.position_ned_m, s.velocity_ned_m_s, s.q_ned_frd
        w, x, y, z = q  # v_body = R(q)^T v_ned
        vb = (
            (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y + w * z) * v[1] + 2 * (x * z - w * y) * v[2],
            2 * (x * y - w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z + w * x) * v[2],
            2 * (x * z + w * y) * v[0] + 2 * (y * z - w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
        )
        r = s.rates_frd_rad_s
        est = self.ap.realism.estimator
        unknown = [math.nan] + [0.0] * 20
        return self.ap.mav.odometry_encode(
            self._us(), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, p[0] - o[1], p[1] - o[0], p[2] + o[2],
            q, vb[0], vb[1], vb[2], r[0], r[1], r[2], unknown, unknown,
            est.reset_counter if est is not None else 0, mav.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100)

    def _global_position_int(self) -> Any:
        s = self.ap.snapshot
        lat, lon, alt = self._geodetic(s.position_m)
        rel = round((s.position_m[2] - self.ap.commander.home_m[2]) * 1000.0)
        v = s.velocity_ned_m_s
        hdg = round(math.degrees(math.pi / 2.0 - s.yaw_enu_rad) * 100.0) % 36000
        return self.ap.mav.global_position_int_encode(
            self._ms(), lat, lon, alt, rel, round(v[0] * 100), round(v[1] * 100), round(v[2] * 100), hdg)

    def _altitude(self) -> Any:
        s = self.ap.snapshot
        amsl = self.ap.config.origin_alt_m + s.position_m[2]
        rel = s.position_m[2] - self.ap.commander.home_m[2]
        local = s.position_m[2] - self.ap.realism.local_origin_m[2]
        return self.ap.mav.altitude_encode(self._us(), amsl, amsl, local, rel, float("nan"), float("nan"))

    def _gps_raw_int(self) -> Any:
        s = self.ap.snapshot
        lat, lon, alt = self._geodetic(s.position_m)
        vel = round(math.hypot(s.velocity_m_s[0], s.velocity_m_s[1]) * 100)
        return self.ap.mav.gps_raw_int_encode(self._us(), mav.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120, vel, 65535, 12)

    def _gps_global_origin(self) -> Any:
        lat, lon, alt = self._geodetic(self.ap.realism.local_origin_m)
        return self.ap.mav.gps_global_origin_encode(lat, lon, alt, self._us())

    def _extended_sys_state(self) -> Any:
        c, s = self.ap.commander, self.ap.snapshot
        landed = mav.MAV_LANDED_STATE_ON_GROUND if (s.landed or not c.armed) else mav.MAV_LANDED_STATE_IN_AIR
        if landed == mav.MAV_LANDED_STATE_IN_AIR and c.mode is Px4Mode.AUTO_TAKEOFF:
            landed = mav.MAV_LANDED_STATE_TAKEOFF
        elif landed == mav.MAV_LANDED_STATE_IN_AIR and c.mode is Px4Mode.AUTO_LAND:
            landed = mav.MAV_LANDED_STATE_LANDING
        return self.ap.mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_UNDEFINED, landed)

    def _battery(self) -> tuple[int, int, int]:
        """(voltage mV, current cA, remaining %) from a linear drain over armed time."""
        frac = max(0.0, 1.0 - self.ap.armed_time_s / self.ap.config.battery_capacity_s)
        volts = 4 * (3.5 + 0.7 * frac)  # a 4S pack from 16.8 V full to 14.0 V empty
        current = 1500 if self.ap.commander.armed else 50
        return int(volts * 1000), current, round(frac * 100)

    def _sys_status(self) -> Any:
        mv, ca, pct = self._battery()
        sensors = _SENSORS
        fs = self.ap.failsafes
        if fs is not None and fs.rc_present(self.ap.t_s):  # sim.realism.pilot: RC (or joystick) as PX4 reports it
            sensors |= mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
        return self.ap.mav.sys_status_encode(sensors, sensors, sensors, 250, mv, ca, pct, 0, 0, 0, 0, 0, 0)

    def _battery_status(self) -> Any:
        mv, ca, pct = self._battery()
        cells = [mv // 4] * 4 + [65535] * 6
        return self.ap.mav.battery_status_encode(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 2500,
                                                 cells, ca, -1, -1, pct)

    def _home_position(self) -> Any:
        home = self.ap.commander.home_m
        lat, lon, alt = self._geodetic(home)
        o = self.ap.realism.local_origin_m
        n = enu_to_ned((home[0] - o[0], home[1] - o[1], home[2] - o[2]))
        return self.ap.mav.home_position_encode(lat, lon, alt, n[0], n[1], n[2], [1.0, 0.0, 0.0, 0.0],
                                                0.0, 0.0, 0.0, self._us())

    def _vfr_hud(self) -> Any:
        s = self.ap.snapshot
        gs = math.hypot(s.velocity_m_s[0], s.velocity_m_s[1])
        hdg = round(math.degrees(math.pi / 2.0 - s.yaw_enu_rad)) % 360
        thr = int(round(100 * float(getattr(self.ap.sim.flight, "thrust_norm", 0.0))))
        return self.ap.mav.vfr_hud_encode(gs, gs, hdg, thr, self.ap.config.origin_alt_m + s.position_m[2], s.velocity_m_s[2])

    def _system_time(self) -> Any:
        return self.ap.mav.system_time_encode(int((self.ap.unix_epoch_s + self.ap.t_s) * 1e6), self._ms())

    def _ug_gripper_status(self) -> Any:
        sim = self.ap.sim
        g = sim.gripper
        force = float(sim.load_cell_n())
        # What the gripper itself knows (realism.gripper): its own beta model, load-cell "attached".
        beta, attached = self.ap.realism.gripper_wire(force, float(g.beta), bool(sim.payload_attached))
        # Mass estimate from the hanging weight (tension reads negative); the GCS refines it in flight.
        mass = max(0.0, -force / 9.81) if attached else 0.0
        return self.ap.mav.ug_gripper_status_encode(
            round(sim.load_cell_sample_t_s * 1e6), force, beta, mass,
            int(classify_beta(beta, g.params)), int(attached), self.ap.last_gripper_action)

    def _autopilot_version(self) -> Any:
        return self.ap.mav.autopilot_version_encode(
            _CAPABILITIES, _PX4_VERSION, _PX4_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 1)
