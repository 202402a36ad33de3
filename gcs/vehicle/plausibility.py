"""Plausibility of telemetry and parameter values from the vehicle (hostile or broken input, issue 13).

`reject_reason(msg)` says why a telemetry message must not reach the state (and so never control):
a non-finite field (NaN/inf from a faulty estimator, a corrupted or forged frame) or a value no
multicopter can have. `VehicleStateTracker` drops such messages and counts them per type
(`telemetry_rejected` in the summary); staleness is the safety supervisor's business, not this one's.
Bounds are far beyond flight (they catch garbage, not aggressive flying): 100 km from the origin,
200 m/s, 2*pi (+ a rounding margin) for an angle, 100 rad/s body rate, 10 kN on the load cell.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["MAX_ABS", "param_reject_reason", "reject_reason"]

MAX_ABS = {
    "position_m": 1e5,
    "velocity_m_s": 200.0,
    "angle_rad": 2 * math.pi + 1e-3,
    "rate_rad_s": 100.0,
    "force_n": 1e4,
    "mass_kg": 1e3,
}
_BETA_SLACK = 0.05  # beta is a volume fraction in [0, 1]; a calibrated sensor may overshoot slightly


def _bad(m: MAVLinkMessage, fields: Iterable[str], bound: float, unit: str) -> str | None:
    for name in fields:
        v = float(getattr(m, name))
        if not math.isfinite(v):
            return f"{name} is not finite ({v})"
        if abs(v) > bound:
            return f"{name} = {v:g} {unit} is beyond +-{bound:g} {unit}"
    return None


def _local_position_ned(m: dialect.MAVLink_local_position_ned_message) -> str | None:
    return (_bad(m, ("x", "y", "z"), MAX_ABS["position_m"], "m")
            or _bad(m, ("vx", "vy", "vz"), MAX_ABS["velocity_m_s"], "m/s"))


def _rates(m: dialect.MAVLink_attitude_message | dialect.MAVLink_attitude_quaternion_message) -> str | None:
    return _bad(m, ("rollspeed", "pitchspeed", "yawspeed"), MAX_ABS["rate_rad_s"], "rad/s")


def _attitude(m: dialect.MAVLink_attitude_message) -> str | None:
    return _bad(m, ("roll", "pitch", "yaw"), MAX_ABS["angle_rad"], "rad") or _rates(m)


def _attitude_quaternion(m: dialect.MAVLink_attitude_quaternion_message) -> str | None:
    bad = _bad(m, ("q1", "q2", "q3", "q4"), 1.5, "") or _rates(m)
    if bad:
        return bad
    norm = math.sqrt(m.q1 ** 2 + m.q2 ** 2 + m.q3 ** 2 + m.q4 ** 2)
    if not 0.9 <= norm <= 1.1:  # float32 rounding keeps a real attitude within 1e-6 of unit length
        return f"quaternion norm {norm:g} is not 1"
    return None


_CELL_DEAD = dialect.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT | dialect.UG_GRIPPER_FLAGS_CONTROLLER_LOST


def _ug_gripper_status(m: dialect.MAVLink_ug_gripper_status_message) -> str | None:
    # NaN is the gripper's honest "unknown" when its flags name the fault: kept, so the GCS sees the fault
    force_unknown = math.isnan(float(m.force)) and m.flags & _CELL_DEAD
    beta_unknown = math.isnan(float(m.beta)) and m.flags & dialect.UG_GRIPPER_FLAGS_CONTROLLER_LOST
    bad = ((None if force_unknown else _bad(m, ("force",), MAX_ABS["force_n"], "N"))
           or (None if beta_unknown else _bad(m, ("beta",), 1.0 + _BETA_SLACK, "")))
    if bad:
        return bad
    if m.beta < -_BETA_SLACK:
        return f"beta = {m.beta:g} is below 0"
    mass = float(m.payload_mass)
    if math.isinf(mass) or abs(mass) > MAX_ABS["mass_kg"]:  # NaN means "unknown" here
        return f"payload_mass = {mass:g} kg is out of range"
    return None


def reject_reason(msg: MAVLinkMessage) -> str | None:
    """Why ``msg`` must be dropped, or None when its values are plausible (or its type is not checked)."""
    match msg:
        case dialect.MAVLink_local_position_ned_message():
            return _local_position_ned(msg)
        case dialect.MAVLink_attitude_message():
            return _attitude(msg)
        case dialect.MAVLink_attitude_quaternion_message():
            return _attitude_quaternion(msg)
        case dialect.MAVLink_ug_gripper_status_message():
            return _ug_gripper_status(msg)
    return None


def param_reject_reason(value: float | int) -> str | None:
    """A REAL32 parameter must be finite (an INT32 one is bit-cast and always is)."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"value is not finite ({value})"
    return None
