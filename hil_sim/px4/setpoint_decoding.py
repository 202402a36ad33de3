"""Offboard setpoint decoding: SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET -> ENU setpoints.

The inbound half of the simulator's MAVLink boundary (the outbound half is
``hil_sim.px4.streams``): NED/FRD on the wire becomes world ENU / body FLU here, through
``aerocommon.frames``, and the result is a :mod:`hil_sim.px4.setpoints` setpoint that the
:class:`~hil_sim.px4.commander.Commander` admits and the flight stack tracks. Decoding honours the
type_mask and frames as PX4's ``mavlink_receiver`` does and rejects (never clamps) what PX4 would
refuse, with the STATUSTEXT text as the exception message.
"""

from __future__ import annotations

import math

from aerocommon.frames import ned_to_enu, quat_ned_frd_to_enu_flu, yaw_enu_to_ned, yaw_ned_to_enu
from aerocommon.types import Vec3
from hil_sim.px4.setpoints import AttitudeSetpoint, TrajectorySetpoint
from mavlink_dialect import jamming_gripper as mav

__all__ = [
    "MAV_FRAME_BODY_NED",
    "MAV_FRAME_LOCAL_NED",
    "MAX_SETPOINT_DISTANCE_M",
    "MAX_SETPOINT_SPEED_M_S",
    "MAX_SETPOINT_YAW_RATE_RAD_S",
    "SetpointRejected",
    "convert_attitude_target",
    "convert_position_target",
]


class SetpointRejected(ValueError):
    """A setpoint message the simulator refuses (PX4 would log it); the text goes to STATUSTEXT."""


# Setpoint sanity limits: beyond these a setpoint is rejected (not clamped), with a STATUSTEXT.
MAX_SETPOINT_SPEED_M_S = 20.0
MAX_SETPOINT_DISTANCE_M = 10_000.0
MAX_SETPOINT_YAW_RATE_RAD_S = 10.0

MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_NED = 8
_POS_BITS, _VEL_BITS = 0b111, 0b111 << 3
_YAW_BIT, _YAW_RATE_BIT = 1 << 10, 1 << 11
_ATT_IGNORE_BIT, _THRUST_IGNORE_BIT = 1 << 7, 1 << 6
_NAN = float("nan")


def _finite(*vals: float) -> bool:
    return all(math.isfinite(v) for v in vals)


def convert_position_target(
    msg: mav.MAVLink_set_position_target_local_ned_message, yaw_enu_rad: float
) -> TrajectorySetpoint:
    """SET_POSITION_TARGET_LOCAL_NED -> ENU setpoint, honouring type_mask as PX4 does.

    Only MAV_FRAME_LOCAL_NED (1) and MAV_FRAME_BODY_NED (8) are accepted (PX4
    mavlink_receiver). In BODY_NED vx/vy are rotated by the current yaw only and vz is world down;
    position is not allowed in BODY_NED. Either x,y,z (position, optional velocity feed-forward)
    or vx,vy,vz must be given; yaw or yaw rate optional.

    Args:
        msg: the decoded message.
        yaw_enu_rad: the vehicle's present yaw, for BODY_NED velocities.

    Raises:
        SetpointRejected: unsupported frame or mask, non-finite or out-of-range values.
    """
    frame = int(msg.coordinate_frame)
    mask = int(msg.type_mask)
    if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED):
        raise SetpointRejected(f"Setpoint: coordinate frame {frame} unsupported (use 1 LOCAL_NED or 8 BODY_NED)")
    use_pos = (mask & _POS_BITS) == 0
    use_vel = (mask & _VEL_BITS) == 0
    if not use_pos and not use_vel:
        raise SetpointRejected(f"Setpoint: type_mask 0x{mask:04X} unsupported (needs x,y,z or vx,vy,vz)")
    if use_pos and frame == MAV_FRAME_BODY_NED:
        raise SetpointRejected("Setpoint: position not allowed in BODY_NED (frame 8)")
    yaw_enu, yaw_rate = _yaw_fields(msg, mask)
    # A yaw rate counts only without a yaw (PX4's trajectory_setpoint takes one of them).
    yaw = yaw_enu if yaw_enu is not None else _NAN
    rate = yaw_rate if (yaw_rate is not None and yaw_enu is None) else _NAN
    vel_enu = _velocity_enu(msg, frame, yaw_enu_rad) if use_vel else None
    if use_pos:
        p = (float(msg.x), float(msg.y), float(msg.z))
        if not _finite(*p) or max(abs(c) for c in p) > MAX_SETPOINT_DISTANCE_M:
            raise SetpointRejected(f"Setpoint: position {p} m out of range (|x| <= {MAX_SETPOINT_DISTANCE_M:g} m)")
        e = ned_to_enu(p)
        return TrajectorySetpoint(
            (float(e[0]), float(e[1]), float(e[2])), vel_enu if vel_enu is not None else (_NAN, _NAN, _NAN), yaw, rate)
    assert vel_enu is not None
    return TrajectorySetpoint.velocity(vel_enu, yaw_rad=yaw, yaw_rate_rad_s=rate)


def _yaw_fields(msg: mav.MAVLink_set_position_target_local_ned_message, mask: int) -> tuple[float | None, float | None]:
    """(yaw ENU [rad], yaw rate ENU [rad/s]) the mask does not ignore (None: ignored)."""
    yaw_enu: float | None = None
    yaw_rate: float | None = None
    if not mask & _YAW_BIT:
        if not _finite(msg.yaw):
            raise SetpointRejected(f"Setpoint: yaw must be finite (got {msg.yaw})")
        yaw_enu = yaw_ned_to_enu(float(msg.yaw))
    if not mask & _YAW_RATE_BIT:
        r = float(msg.yaw_rate)
        if not _finite(r) or abs(r) > MAX_SETPOINT_YAW_RATE_RAD_S:
            raise SetpointRejected(f"Setpoint: yaw rate {r:.3g} rad/s out of range (|r| <= {MAX_SETPOINT_YAW_RATE_RAD_S:g})")
        yaw_rate = -r  # NED yaw rate is clockwise-positive about down; ENU is CCW about up
    return yaw_enu, yaw_rate


def _velocity_enu(msg: mav.MAVLink_set_position_target_local_ned_message, frame: int, yaw_enu_rad: float) -> Vec3:
    """The message's velocity in world ENU (BODY_NED: forward/right rotated by the present heading)."""
    v = (float(msg.vx), float(msg.vy), float(msg.vz))
    if not _finite(*v) or math.hypot(*v) > MAX_SETPOINT_SPEED_M_S:
        raise SetpointRejected(f"Setpoint: velocity {math.hypot(*v):.3g} m/s out of range (|v| <= {MAX_SETPOINT_SPEED_M_S:g})")
    if frame == MAV_FRAME_BODY_NED:
        # Rotate forward/right by the heading (NED yaw), keep down as world down.
        psi = yaw_enu_to_ned(yaw_enu_rad)
        c, s = math.cos(psi), math.sin(psi)
        v = (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])
    e = ned_to_enu(v)
    return (float(e[0]), float(e[1]), float(e[2]))


def convert_attitude_target(msg: mav.MAVLink_set_attitude_target_message) -> AttitudeSetpoint:
    """SET_ATTITUDE_TARGET (quaternion NED/FRD + normalised thrust) -> ENU/FLU attitude setpoint.

    Raises:
        SetpointRejected: attitude or thrust ignored by the mask, bad quaternion, thrust outside [0, 1].
    """
    mask = int(msg.type_mask)
    if mask & _ATT_IGNORE_BIT or mask & _THRUST_IGNORE_BIT:
        raise SetpointRejected(f"Attitude setpoint: type_mask 0x{mask:02X} unsupported (needs attitude and thrust)")
    q = tuple(float(c) for c in msg.q)
    thrust = float(msg.thrust)
    if not _finite(*q) or abs(math.sqrt(sum(c * c for c in q)) - 1.0) > 0.1:
        raise SetpointRejected(f"Attitude setpoint: quaternion {q} is not a unit quaternion")
    if not _finite(thrust) or not 0.0 <= thrust <= 1.0:
        raise SetpointRejected(f"Attitude setpoint: thrust {thrust:.3g} outside [0, 1]")
    qe = quat_ned_frd_to_enu_flu(q)
    return AttitudeSetpoint((float(qe[0]), float(qe[1]), float(qe[2]), float(qe[3])), thrust)
