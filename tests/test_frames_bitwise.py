"""aerocommon.frames' float-list conversions give bit for bit what the numpy-scalar versions gave.

A lockstep run must not change when a conversion gets faster (issue 16): the references below are
the earlier implementations, compared on random inputs with `==` on every element (not approx).
"""

from __future__ import annotations

import math

import numpy as np

from aerocommon import frames


def _ref_swap(v):
    a = np.asarray(v, dtype=float)
    return np.array([a[1], a[0], -a[2]])


def _ref_body(v):
    a = np.asarray(v, dtype=float)
    return np.array([a[0], -a[1], -a[2]])


def _ref_quat_multiply(a, b):
    aw, ax, ay, az = np.asarray(a, dtype=float)
    bw, bx, by, bz = np.asarray(b, dtype=float)
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def _ref_euler(q_wxyz):
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _ref_ned_frd_to_enu_flu(q):
    s = math.sqrt(0.5)
    p = _ref_quat_multiply(_ref_quat_multiply(np.array([0.0, s, s, 0.0]), np.asarray(q, dtype=float)),
                           np.array([0.0, 1.0, 0.0, 0.0]))
    p = p / np.linalg.norm(p)
    return -p if p[0] < 0.0 else p


def _bits(a) -> list[bytes]:
    return [np.float64(x).tobytes() for x in np.ravel(a)]


class TestFramesBitwise:
    def test_that_vectors_quaternions_and_euler_angles_match_the_numpy_scalar_versions_bit_for_bit(self) -> None:
        rng = np.random.default_rng(7)
        for _ in range(3000):
            v = rng.normal(size=3) * 10.0 ** rng.integers(-3, 4)
            for fn in (frames.ned_to_enu, frames.enu_to_ned):
                assert _bits(fn(v)) == _bits(_ref_swap(v)) and _bits(fn(list(v))) == _bits(_ref_swap(v))
            for fn in (frames.frd_to_flu, frames.flu_to_frd):
                assert _bits(fn(v)) == _bits(_ref_body(v))
            a, b = rng.normal(size=4), rng.normal(size=4)
            assert _bits(frames.quat_multiply(a, b)) == _bits(_ref_quat_multiply(a, b))
            q = a.astype(np.float32).astype(float)  # as decoded from a float32 MAVLink field
            assert _bits(frames.quat_ned_frd_to_enu_flu(q.tolist())) == _bits(_ref_ned_frd_to_enu_flu(q))
            assert _bits(frames.euler_from_quat(q)) == _bits(_ref_euler(q))
        for v in ([0.0, -0.0, 0.0], [math.inf, -math.inf, 1.0]):  # signed zeros and infinities too
            assert _bits(frames.ned_to_enu(v)) == _bits(_ref_swap(v)) and _bits(frames.frd_to_flu(v)) == _bits(_ref_body(v))
