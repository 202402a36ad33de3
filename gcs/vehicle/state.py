"""Vehicle state from telemetry, in ENU/FLU on the vehicle's clock (sans-IO).

:class:`VehicleStateTracker` takes received MAVLink messages (``handle(msg)``) and keeps
a :class:`VehicleState` snapshot -- the one meaning of "vehicle state" in the GCS: what
telemetry says, in world ENU / body FLU. The autopilot's NED/FRD is converted here through
:mod:`aerocommon.frames`:

* LOCAL_POSITION_NED -> position/velocity ENU; ATTITUDE_QUATERNION (preferred) or
  ATTITUDE -> attitude quaternion body FLU -> world ENU, yaw REP-103, body rates FLU;
* HEARTBEAT from the autopilot (target system/component only, as MAVSDK) -> armed,
  flight mode (decoded by the autopilot profile into a neutral `FlightMode`), system status; EXTENDED_SYS_STATE -> landed state;
* UG_GRIPPER_STATUS -> load-cell force (compression +), beta, state, attachment, fault flags; from the
  gripper's own component (found by its HEARTBEAT, :mod:`gcs.vehicle.gripper`) or from the autopilot;
* GPS_GLOBAL_ORIGIN -> the estimator's geodetic origin (for a geodetic mission frame).

Frames: LOCAL_POSITION_NED is relative to the autopilot's estimator origin (PX4: where it booted);
`VehicleStateTracker.anchor(offset)` (set once at preflight, `gcs.flight.preflight.anchor_offset`) maps it
into the mission frame, so obstacles, payload and drop-off stay in mission coordinates everywhere.

Vehicle time ``t_s`` comes from the messages' ``time_boot_ms`` / ``time_usec`` (the
core runs on it); the latest value seen is kept (it never goes backwards).

Non-finite or impossible values (`gcs.vehicle.plausibility`) drop the whole message, counted in `rejected`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from aerocommon import frames
from aerocommon.types import Vec3
from gcs.autopilot import PX4, AutopilotProfile, FlightMode
from gcs.vehicle.gripper import GripperWatch
from gcs.vehicle.plausibility import reject_reason
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["GripperStatus", "VehicleState", "VehicleStateTracker", "TELEMETRY_TYPES"]

TELEMETRY_TYPES = ("HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "ATTITUDE_QUATERNION",
                   "EXTENDED_SYS_STATE", "UG_GRIPPER_STATUS", "GPS_GLOBAL_ORIGIN", "ODOMETRY", "ATTITUDE_TARGET")


def _zeros() -> np.ndarray:
    return np.zeros(3)


@dataclass(frozen=True, slots=True)
class GripperStatus:
    """The jamming gripper, from UG_GRIPPER_STATUS."""

    t_s: float = math.nan  # vehicle time of the reading [s]
    force_n: float = math.nan  # load cell, compression positive [N]
    beta: float = math.nan  # free volume, 1 open .. 0 jammed
    state: int = dialect.UG_GRIPPER_STATE_OPEN  # UG_GRIPPER_STATE
    payload_attached: bool = False
    payload_mass_kg: float = math.nan
    last_action: int = 0  # UG_GRIPPER_ACTION (0 before any)
    flags: int = 0  # UG_GRIPPER_FLAGS: faults (a dead cell reads NaN force with LOAD_CELL_FAULT)

    @property
    def closed(self) -> bool:
        return self.state == dialect.UG_GRIPPER_STATE_CLOSED


@dataclass(frozen=True, slots=True)
class VehicleState:
    """What the GCS knows of the vehicle. Frames: world ENU, body FLU; SI units."""

    t_s: float = 0.0  # latest vehicle time seen [s since boot]
    position_enu_m: np.ndarray = field(default_factory=_zeros)
    velocity_enu_m_s: np.ndarray = field(default_factory=_zeros)
    position_t_s: float = math.nan  # vehicle time of the position [s]; NaN before any
    local_position_enu_m: np.ndarray = field(default_factory=_zeros)  # the autopilot's own local frame, unanchored
    gps_origin: tuple[float, float, float] | None = None  # GPS_GLOBAL_ORIGIN (lat_deg, lon_deg, alt_m AMSL)
    q_enu_flu: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    roll_rad: float = 0.0  # about body x (forward), REP-103
    pitch_rad: float = 0.0  # about body y (left): nose down is positive
    yaw_rad: float = 0.0  # from +x (east) counter-clockwise
    body_rates_flu_rad_s: np.ndarray = field(default_factory=_zeros)
    attitude_t_s: float = math.nan
    armed: bool = False
    mode: FlightMode = FlightMode.UNKNOWN  # UNKNOWN until a heartbeat (or for an undecodable custom mode)
    mode_name: str = ""  # the autopilot's own name for it ("OFFBOARD", "AUTO.LOITER"), for logs
    custom_mode: int = 0
    base_mode: int = 0
    system_status: int = dialect.MAV_STATE_UNINIT
    autopilot: int = dialect.MAV_AUTOPILOT_INVALID
    heartbeats: int = 0
    landed_state: int = dialect.MAV_LANDED_STATE_UNDEFINED
    gripper: GripperStatus = field(default_factory=GripperStatus)
    thrust_setpoint: float = math.nan  # ATTITUDE_TARGET.thrust: the autopilot's commanded collective thrust [0, 1]
    thrust_setpoint_t_s: float = math.nan

    @property
    def in_air(self) -> bool:
        return self.landed_state in (dialect.MAV_LANDED_STATE_IN_AIR, dialect.MAV_LANDED_STATE_TAKEOFF,
                                     dialect.MAV_LANDED_STATE_LANDING)

    @property
    def on_ground(self) -> bool:
        return self.landed_state == dialect.MAV_LANDED_STATE_ON_GROUND

    @property
    def altitude_m(self) -> float:
        """Height above the local origin (ENU z) [m]."""
        return float(self.position_enu_m[2])


_RESET_SAMPLES = 10  # LOCAL_POSITION_NED samples averaged on each side of an estimator reset (0.1 s)


@dataclass(slots=True)
class _ResetEstimate:
    """An estimator reset whose jump is being refined: where the estimate was just before it (moved to
    the reset's time), the first guess of the jump, and the fresh samples moved back to that time."""

    t_s: float
    before_m: np.ndarray
    first_delta_m: np.ndarray
    after: list[np.ndarray] = field(default_factory=list)


class VehicleStateTracker:
    """Folds telemetry into a :class:`VehicleState` (replaced, never mutated, on each update).

    Updates are gathered and the snapshot is rebuilt when ``state`` is read (at 100 Hz telemetry a
    lockstep tick brings three to four messages and reads the state once: one rebuild instead of
    one per message, and one attitude conversion for the newest attitude; issue 16). What a reader
    sees is the same as with a rebuild per message: later changes of a field overwrite earlier ones.

    Args:
        system_id, component_id: the autopilot whose HEARTBEATs count (PX4: 1, 1).
        profile: decodes the HEARTBEAT's custom mode (default PX4).
        gripper_component: the gripper's component id (None: found by its HEARTBEAT type).
    """

    def __init__(self, system_id: int = 1, component_id: int = 1, profile: AutopilotProfile = PX4,
                 gripper_component: int | None = None) -> None:
        self.system_id = system_id
        self.component_id = component_id
        self.gripper_watch = GripperWatch(component_id, gripper_component)  # the gripper as a component
        self.profile = profile
        self._state = VehicleState()
        self._pending: dict[str, Any] = {}  # changes not yet in _state (applied when state is read)
        self._attitude_raw: tuple[float, list[float], list[float]] | None = None  # newest, unconverted
        self._t_s = self._state.t_s  # latest vehicle time, pending changes included
        self._heartbeats = 0
        self.heard = 0  # messages of any handled type from the autopilot (the link is alive while it grows)
        # messages dropped for implausible values (gcs.vehicle.plausibility), per type; never reach the state
        self.rejected: dict[str, int] = {}
        self.last_rejection: str | None = None
        # mission frame = autopilot local ENU + this offset (set once at preflight by `anchor`); the one
        # place where the autopilot's frame (its estimator origin) becomes the mission's
        self.origin_offset_enu_m = np.zeros(3)
        self._handlers: dict[str, Callable[[Any], dict[str, object]]] = {
            "HEARTBEAT": self._on_heartbeat, "LOCAL_POSITION_NED": self._on_local_position_ned,
            "GPS_GLOBAL_ORIGIN": self._on_gps_global_origin, "ATTITUDE_QUATERNION": self._on_attitude_quaternion,
            "ATTITUDE": self._on_attitude, "EXTENDED_SYS_STATE": self._on_extended_sys_state,
            "UG_GRIPPER_STATUS": self._on_ug_gripper_status, "ODOMETRY": self._on_odometry,
            "ATTITUDE_TARGET": self._on_attitude_target}
        # the estimator's position resets (ODOMETRY.reset_counter), absorbed into the mission frame
        self._odometry: tuple[float, np.ndarray, int] | None = None  # (t, local ENU, counter) of the last
        self._recent: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=30)  # LOCAL_POSITION_NED
        self._reset: _ResetEstimate | None = None  # a reset's jump being refined on fresh samples
        self.estimator_resets = 0
        self.last_reset_delta_enu_m: np.ndarray | None = None

    @property
    def state(self) -> VehicleState:
        """The snapshot of everything handled so far."""
        if self._attitude_raw is not None:
            t, q_ned_frd, rates_frd = self._attitude_raw
            self._attitude_raw = None
            self._pending.update(self._attitude(t, q_ned_frd, rates_frd))
        if self._pending:
            self._state = replace(self._state, **self._pending)
            self._pending = {}
        return self._state

    @state.setter
    def state(self, value: VehicleState) -> None:
        self._pending, self._attitude_raw = {}, None
        self._state = value
        self._t_s, self._heartbeats = value.t_s, value.heartbeats

    def anchor(self, offset_enu_m: np.ndarray | Vec3) -> None:
        """Map the autopilot's local frame into the mission frame: position = local + offset."""
        self.origin_offset_enu_m = np.asarray(offset_enu_m, dtype=float).reshape(3).copy()
        local = self.state.local_position_enu_m
        self.state = replace(self.state, position_enu_m=local + self.origin_offset_enu_m)

    def handle(self, msg: MAVLinkMessage) -> bool:
        """Update from ``msg``; return True if the state changed."""
        if msg.get_srcSystem() != self.system_id:
            return False
        if msg.get_srcComponent() != self.component_id:
            return self._from_component(msg)
        self.heard += 1
        mtype = msg.get_type()
        if mtype == "UG_GRIPPER_STATUS" and not self.gripper_watch.accepts_status(self.component_id):
            return False
        handler = self._handlers.get(mtype)
        if handler is None:
            return False
        reason = reject_reason(msg)
        if reason is not None:
            self.rejected[mtype] = self.rejected.get(mtype, 0) + 1
            self.last_rejection = f"{mtype}: {reason}"
            return False
        changes = handler(msg)
        if not changes:
            return False
        self._pending.update(changes)
        return True

    def _from_component(self, msg: MAVLinkMessage) -> bool:
        """Another component of the vehicle: the gripper's HEARTBEAT and status; the rest is not ours.

        Its status is stamped with the vehicle time at arrival (the gripper's clock is its own) and
        neither advances vehicle time nor counts as the autopilot heard.
        """
        comp = msg.get_srcComponent()
        if isinstance(msg, dialect.MAVLink_heartbeat_message):
            self.gripper_watch.on_heartbeat(comp, msg.type, msg.system_status)
            return False
        if not isinstance(msg, dialect.MAVLink_ug_gripper_status_message) \
                or not self.gripper_watch.accepts_status(comp):
            return False
        if (reason := reject_reason(msg)) is not None:
            self.rejected["UG_GRIPPER_STATUS"] = self.rejected.get("UG_GRIPPER_STATUS", 0) + 1
            self.last_rejection = f"UG_GRIPPER_STATUS: {reason}"
            return False
        self._pending["gripper"] = _gripper_status(msg, self._t_s)
        return True

    def _t(self, t_s: float) -> float:
        self._t_s = max(self._t_s, t_s)
        return self._t_s

    def _on_heartbeat(self, m: dialect.MAVLink_heartbeat_message) -> dict[str, object]:
        if m.get_srcComponent() != self.component_id or m.type == dialect.MAV_TYPE_GCS:
            return {}
        decoded = self.profile.decode_mode(m.base_mode, m.custom_mode)
        self._heartbeats += 1
        return dict(armed=bool(m.base_mode & dialect.MAV_MODE_FLAG_SAFETY_ARMED),
                    mode=decoded.mode, mode_name=decoded.name, custom_mode=m.custom_mode,
                    base_mode=m.base_mode, system_status=m.system_status, autopilot=m.autopilot,
                    heartbeats=self._heartbeats)

    def _on_local_position_ned(self, m: dialect.MAVLink_local_position_ned_message) -> dict[str, object]:
        t = m.time_boot_ms * 1e-3
        local = frames.ned_to_enu([m.x, m.y, m.z])
        vel = frames.ned_to_enu([m.vx, m.vy, m.vz])
        self._recent.append((t, local, vel))
        if self._reset is not None:
            self._refine_reset(t, local, vel)
        return dict(position_enu_m=local + self.origin_offset_enu_m, local_position_enu_m=local,
                    velocity_enu_m_s=vel, position_t_s=t, t_s=self._t(t))

    def _refine_reset(self, t: float, local: np.ndarray, vel: np.ndarray) -> None:
        """After a reset: once `_RESET_SAMPLES` fresh samples are in, the jump is their mean (moved back to
        the reset by the velocity) minus the mean before; the offset takes the difference to the first
        guess (a step of the order of the estimate's noise, 1-3 cm)."""
        r = self._reset
        if r is None or t < r.t_s:
            return
        r.after.append(local - vel * (t - r.t_s))
        if len(r.after) < _RESET_SAMPLES:
            return
        delta = np.mean(r.after, axis=0) - r.before_m
        self.origin_offset_enu_m = self.origin_offset_enu_m - (delta - r.first_delta_m)
        self.last_reset_delta_enu_m = delta
        self._reset = None

    def _on_odometry(self, m: dialect.MAVLink_odometry_message) -> dict[str, object]:
        """A change of the estimator's reset counter: its local position jumped by what the samples just
        before it, moved on by their velocity, do not explain. The mission frame absorbs it (offset
        minus the jump), so the world (obstacles, payload, setpoints) stays where it physically is, as
        PX4's own flight tasks shift their setpoints by the reset's delta."""
        if m.frame_id != dialect.MAV_FRAME_LOCAL_NED or not all(math.isfinite(c) for c in (m.x, m.y, m.z)):
            return {}
        t = m.time_usec * 1e-6
        local = frames.ned_to_enu([m.x, m.y, m.z])
        prev, self._odometry = self._odometry, (t, local, int(m.reset_counter))
        if prev is None or int(m.reset_counter) == prev[2]:
            return {}
        # where the estimate was before the reset (the mean of the last samples surely before it, moved on
        # to t by their velocity; one noisy sample would put 2-3 cm of EKF2 noise into the frame)
        before = [(ti, pi, vi) for ti, pi, vi in self._recent if ti <= prev[0] + 1e-6][-_RESET_SAMPLES:]
        if before:
            before_m = np.mean([pi + vi * (t - ti) for ti, pi, vi in before], axis=0)
        else:
            v = self._pending.get("velocity_enu_m_s", self._state.velocity_enu_m_s)
            before_m = prev[1] + np.asarray(v, dtype=float) * max(0.0, t - prev[0])
        delta = local - before_m
        self.origin_offset_enu_m = self.origin_offset_enu_m - delta
        self.estimator_resets += 1
        self.last_reset_delta_enu_m = delta
        self._reset = _ResetEstimate(t, before_m, delta)
        for ti, pi, vi in self._recent:  # samples from the reset on that came before this message
            if ti >= t - 1e-6:
                self._refine_reset(ti, pi, vi)
        latest = self._pending.get("local_position_enu_m", self._state.local_position_enu_m)
        return dict(position_enu_m=np.asarray(latest, dtype=float) + self.origin_offset_enu_m)

    def _on_gps_global_origin(self, m: dialect.MAVLink_gps_global_origin_message) -> dict[str, object]:
        return dict(gps_origin=(m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3))

    @staticmethod
    def _attitude(t: float, q_ned_frd: list[float], rates_frd: list[float]) -> dict[str, object]:
        q = frames.quat_ned_frd_to_enu_flu(q_ned_frd)
        roll, pitch, yaw = frames.euler_from_quat(q)
        return dict(q_enu_flu=q, roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw,
                    body_rates_flu_rad_s=frames.rates_frd_to_flu(rates_frd))

    def _defer_attitude(self, t: float, q_ned_frd: list[float], rates_frd: list[float]) -> dict[str, object]:
        # converted when the state is read: only the newest of the attitudes that arrived meanwhile
        self._attitude_raw = (t, q_ned_frd, rates_frd)
        return dict(attitude_t_s=t, t_s=self._t(t))

    def _on_attitude_quaternion(self, m: dialect.MAVLink_attitude_quaternion_message) -> dict[str, object]:
        q = [float(m.q1), float(m.q2), float(m.q3), float(m.q4)]
        # (reject_reason already refused non-finite values and a norm off 1; kept for direct callers)
        if not all(math.isfinite(c) for c in q) or math.sqrt(sum(c * c for c in q)) < 1e-6:
            return {}
        return self._defer_attitude(m.time_boot_ms * 1e-3, q, [m.rollspeed, m.pitchspeed, m.yawspeed])

    def _on_attitude(self, m: dialect.MAVLink_attitude_message) -> dict[str, object]:
        q = frames.quat_from_euler(m.roll, m.pitch, m.yaw).tolist()
        return self._defer_attitude(m.time_boot_ms * 1e-3, q, [m.rollspeed, m.pitchspeed, m.yawspeed])

    def _on_attitude_target(self, m: dialect.MAVLink_attitude_target_message) -> dict[str, object]:
        thrust = float(m.thrust)
        if not (math.isfinite(thrust) and 0.0 <= thrust <= 1.0):
            return {}
        return dict(thrust_setpoint=thrust, thrust_setpoint_t_s=m.time_boot_ms * 1e-3)

    def _on_extended_sys_state(self, m: dialect.MAVLink_extended_sys_state_message) -> dict[str, object]:
        return dict(landed_state=m.landed_state)

    def _on_ug_gripper_status(self, m: dialect.MAVLink_ug_gripper_status_message) -> dict[str, object]:
        t = m.time_usec * 1e-6      # served by the autopilot (old topology): on vehicle time
        return dict(gripper=_gripper_status(m, t), t_s=self._t(t))


def _gripper_status(m: dialect.MAVLink_ug_gripper_status_message, t_s: float) -> GripperStatus:
    return GripperStatus(t_s=t_s, force_n=m.force, beta=m.beta, state=m.state,
                         payload_attached=bool(m.payload_attached), payload_mass_kg=m.payload_mass,
                         last_action=m.last_action, flags=m.flags)
