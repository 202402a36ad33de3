"""Offboard setpoint message builders: ENU/FLU in, PX4's NED/FRD on the wire.

This is the boundary where our frames meet PX4's (via :mod:`aerocommon.frames`):

* body velocity (FLU: forward, left, up) -> SET_POSITION_TARGET_LOCAL_NED in
  MAV_FRAME_BODY_NED, as MAVSDK's ``set_velocity_body``. PX4 rotates vx/vy by the yaw
  only and takes vz as world down, so the body here is the yaw-aligned frame:
  (f, l, u) -> (f, -l, -u). Yaw rate CCW about up -> CW about down: negated.
* world velocity ENU -> MAV_FRAME_LOCAL_NED, with a yaw (REP-103 -> heading) or a yaw rate.
* attitude (body FLU -> world ENU quaternion) + normalised collective thrust in [0, 1]
  -> SET_ATTITUDE_TARGET (quaternion FRD -> NED), optionally with body rates.

Type masks (common.xml POSITION_TARGET_TYPEMASK; a set bit means "ignore").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aerocommon import frames
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = [
    "MASK_VELOCITY_YAW", "MASK_VELOCITY_YAW_RATE", "MASK_VELOCITY_ONLY", "Target",
    "velocity_body_msg", "velocity_enu_msg", "attitude_thrust_msg",
]

MASK_VELOCITY_YAW_RATE = 0x05C7  # 1479: use vx, vy, vz and yaw_rate (MAVSDK set_velocity_body)
MASK_VELOCITY_YAW = 0x09C7  # 2503: use vx, vy, vz and yaw (MAVSDK set_velocity_ned)
MASK_VELOCITY_ONLY = 0x0DC7  # 3527: vx, vy, vz; hold the current heading
_ATT_IGNORE_RATES = (dialect.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                     | dialect.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                     | dialect.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)


@dataclass(frozen=True, slots=True)
class Target:
    """Who a setpoint is for (PX4: system 1, autopilot component 1)."""

    system_id: int = 1
    component_id: int = 1


def _vec3(v: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    # math.isfinite per element: the same test as np.all(np.isfinite(a)) at a tenth of its cost (100 Hz)
    if a.shape != (3,) or not all(map(math.isfinite, a.tolist())):
        msg = f"{name} must be 3 finite numbers (got {v!r})"
        raise ValueError(msg)
    return a


def velocity_body_msg(mav: dialect.MAVLink, target: Target, time_boot_ms: int, vel_flu_m_s: ArrayLike,
                      yaw_rate_rad_s: float = 0.0, *, frame: int = dialect.MAV_FRAME_BODY_NED) -> MAVLinkMessage:
    """Velocity in the yaw-aligned body frame (FLU) [m/s] with a yaw rate (CCW +) [rad/s]."""
    v = frames.flu_to_frd(_vec3(vel_flu_m_s, "vel_flu_m_s"))
    return mav.set_position_target_local_ned_encode(
        time_boot_ms & 0xFFFFFFFF, target.system_id, target.component_id, frame, MASK_VELOCITY_YAW_RATE,
        0.0, 0.0, 0.0, v[0], v[1], v[2], 0.0, 0.0, 0.0, 0.0, -float(yaw_rate_rad_s))


def velocity_enu_msg(mav: dialect.MAVLink, target: Target, time_boot_ms: int, vel_enu_m_s: ArrayLike,
                     yaw_rad: float | None = None, yaw_rate_rad_s: float | None = None) -> MAVLinkMessage:
    """World velocity ENU [m/s] with either a yaw (REP-103) [rad], a yaw rate (CCW +) [rad/s], or neither."""
    if yaw_rad is not None and yaw_rate_rad_s is not None:
        msg = "give yaw_rad or yaw_rate_rad_s, not both"
        raise ValueError(msg)
    v = frames.enu_to_ned(_vec3(vel_enu_m_s, "vel_enu_m_s"))
    yaw, rate, mask = 0.0, 0.0, MASK_VELOCITY_ONLY
    if yaw_rad is not None:
        yaw, mask = frames.yaw_enu_to_ned(float(yaw_rad)), MASK_VELOCITY_YAW
    elif yaw_rate_rad_s is not None:
        rate, mask = -float(yaw_rate_rad_s), MASK_VELOCITY_YAW_RATE
    return mav.set_position_target_local_ned_encode(
        time_boot_ms & 0xFFFFFFFF, target.system_id, target.component_id, dialect.MAV_FRAME_LOCAL_NED, mask,
        0.0, 0.0, 0.0, v[0], v[1], v[2], 0.0, 0.0, 0.0, yaw, rate)


def attitude_thrust_msg(mav: dialect.MAVLink, target: Target, time_boot_ms: int, q_enu_flu: ArrayLike, thrust: float,
                        body_rates_flu_rad_s: ArrayLike | None = None) -> MAVLinkMessage:
    """Attitude (w, x, y, z; body FLU -> world ENU) and normalised thrust in [0, 1]."""
    if not 0.0 <= thrust <= 1.0:
        msg = f"normalised thrust must be in [0, 1] (got {thrust})"
        raise ValueError(msg)
    q = np.asarray(q_enu_flu, dtype=float)
    if q.shape != (4,) or not all(map(math.isfinite, q.tolist())) or np.linalg.norm(q) < 1e-6:
        msg = f"q_enu_flu must be a (w, x, y, z) quaternion (got {q_enu_flu!r})"
        raise ValueError(msg)
    q_ned = frames.quat_enu_flu_to_ned_frd(q)
    if body_rates_flu_rad_s is None:
        rates, mask = np.zeros(3), _ATT_IGNORE_RATES
    else:
        rates, mask = frames.rates_flu_to_frd(_vec3(body_rates_flu_rad_s, "body_rates_flu_rad_s")), 0
    return mav.set_attitude_target_encode(
        time_boot_ms & 0xFFFFFFFF, target.system_id, target.component_id, mask,
        [float(x) for x in q_ned], float(rates[0]), float(rates[1]), float(rates[2]), float(thrust))
