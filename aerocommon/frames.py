"""Frames: the only module that knows PX4's NED/FRD.

Inside aerograsp everything is world ENU (x east, y north, z up), body FLU (x forward,
y left, z up) and yaw from +x counter-clockwise (REP-103, as MAVROS). PX4 speaks world
NED (x north, y east, z down), body FRD and yaw from north clockwise. Convert here,
at the MAVLink boundary, and nowhere else (the simulator's 100 Hz telemetry keeps pure-Python
copies of two of these conversions, tested against them: ``hil_sim.px4.streams``).

The world change ENU <-> NED swaps x and y and negates z; the body change FLU <-> FRD
negates y and z (a rotation of pi about body x). Both are involutions, so each pair of
functions below is the same map applied twice returning the input.

Quaternions are (w, x, y, z), Hamilton, active, body-to-world: v_world = q * v_body * q^-1.

The camera uses the optical frame (OpenCV): x to the image's right, y down, z along the
optical axis.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "enu_to_ned",
    "ned_to_enu",
    "flu_to_frd",
    "frd_to_flu",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
    "wrap_pi",
    "quat_enu_flu_to_ned_frd",
    "quat_ned_frd_to_enu_flu",
    "rates_flu_to_frd",
    "rates_frd_to_flu",
    "quat_multiply",
    "quat_to_rotation",
    "rotation_to_quat",
    "quat_from_yaw",
    "yaw_from_quat",
    "euler_from_quat",
    "quat_from_euler",
    "camera_to_body_rotation",
]

Vec = NDArray[np.float64]

# q_NED_from_ENU: the rotation taking ENU world vectors to NED world vectors, as a
# quaternion. The matrix [[0,1,0],[1,0,0],[0,0,-1]] is a rotation of pi about the axis
# (1, 1, 0)/sqrt(2).
_S = math.sqrt(0.5)
_Q_NED_ENU = np.array([0.0, _S, _S, 0.0])
# q_FLU_from_FRD: rotation of pi about body x.
_Q_FLU_FRD = np.array([0.0, 1.0, 0.0, 0.0])


# The small conversions below work on Python floats (``tolist``): the same IEEE operations as on
# numpy scalars, bit for bit, at a fraction of their per-element cost (they run per telemetry message).


def enu_to_ned(v: ArrayLike) -> Vec:
    """Position or velocity, world ENU -> world NED: (e, n, u) -> (n, e, -u)."""
    e, n, u = np.asarray(v, dtype=float).tolist()
    return np.array([n, e, -u])


def ned_to_enu(v: ArrayLike) -> Vec:
    """Position or velocity, world NED -> world ENU: (n, e, d) -> (e, n, -d)."""
    n, e, d = np.asarray(v, dtype=float).tolist()
    return np.array([e, n, -d])


def flu_to_frd(v: ArrayLike) -> Vec:
    """Body vector FLU -> FRD: (f, l, u) -> (f, -l, -u)."""
    f, l_, u = np.asarray(v, dtype=float).tolist()
    return np.array([f, -l_, -u])


def frd_to_flu(v: ArrayLike) -> Vec:
    """Body vector FRD -> FLU: (f, r, d) -> (f, -r, -d)."""
    f, r, d = np.asarray(v, dtype=float).tolist()
    return np.array([f, -r, -d])


rates_flu_to_frd = flu_to_frd
rates_frd_to_flu = frd_to_flu


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_enu_to_ned(yaw_rad: float) -> float:
    """Yaw from +x(east) CCW -> heading from north CW: psi_ned = pi/2 - psi_enu."""
    return wrap_pi(math.pi / 2.0 - yaw_rad)


def yaw_ned_to_enu(yaw_rad: float) -> float:
    """Heading from north CW -> yaw from +x(east) CCW: psi_enu = pi/2 - psi_ned."""
    return wrap_pi(math.pi / 2.0 - yaw_rad)


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Vec:
    """Hamilton product a*b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = np.asarray(a, dtype=float).tolist()
    bw, bx, by, bz = np.asarray(b, dtype=float).tolist()
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def _canonical(q: Vec) -> Vec:
    """Unit quaternion with w >= 0 (q and -q are the same rotation)."""
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0.0 else q


def quat_enu_flu_to_ned_frd(q_wxyz: ArrayLike) -> Vec:
    """Attitude body(FLU)->world(ENU) -> attitude body(FRD)->world(NED).

    q_NED_FRD = q_NED_ENU * q_ENU_FLU * q_FLU_FRD.
    """
    q = np.asarray(q_wxyz, dtype=float)
    return _canonical(quat_multiply(quat_multiply(_Q_NED_ENU, q), _Q_FLU_FRD))


def quat_ned_frd_to_enu_flu(q_wxyz: ArrayLike) -> Vec:
    """Attitude body(FRD)->world(NED) -> attitude body(FLU)->world(ENU).

    Both fixed rotations are their own inverses (rotations by pi), so the same product.
    """
    q = np.asarray(q_wxyz, dtype=float)
    return _canonical(quat_multiply(quat_multiply(_Q_NED_ENU, q), _Q_FLU_FRD))


def quat_to_rotation(q_wxyz: ArrayLike) -> NDArray[np.float64]:
    """3x3 rotation matrix of a unit (w, x, y, z) quaternion (body -> world)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_to_quat(r: ArrayLike) -> Vec:
    """Unit (w, x, y, z) quaternion, w >= 0, of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    return _canonical(q)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Vec:
    """(w, x, y, z) from intrinsic Z-Y-X (yaw, pitch, roll) angles, in the frame they are given in."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def euler_from_quat(q_wxyz: ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad], intrinsic Z-Y-X, of a (w, x, y, z) quaternion."""
    w, x, y, z = (np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)).tolist()
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_from_yaw(yaw_rad: float) -> Vec:
    """Level attitude with the given yaw (about the world up/down axis of its frame)."""
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


def yaw_from_quat(q_wxyz: ArrayLike) -> float:
    """Yaw [rad] of a (w, x, y, z) quaternion (Z-Y-X convention)."""
    return euler_from_quat(q_wxyz)[2]


def camera_to_body_rotation(yaw_deg: float, pitch_down_deg: float) -> NDArray[np.float64]:
    """R_body_cam: optical-frame axes expressed in body FLU (columns x_c, y_c, z_c).

    The optical axis points at azimuth ``yaw_deg`` in the body (0 = forward, -90 = along
    body -y, to the right, +90 = left) and ``pitch_down_deg`` below the body's xy plane.
    The image has no roll: x_c (image right) stays in the body xy plane.
    """
    y = math.radians(yaw_deg)
    p = math.radians(pitch_down_deg)
    forward = np.array([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), -math.sin(p)])
    right = np.array([math.sin(y), -math.cos(y), 0.0])
    down = np.cross(forward, right)
    return np.column_stack([right, down, forward])
