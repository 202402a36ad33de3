"""Camera -> body -> world ENU, with the vehicle pose interpolated at the frame's time.

    p_world = p_body_world(t) + R_world_body(t) (p_mount_body + R_body_cam p_cam)

i.e. the inverse of the paper's  C p_vis = (W T_B  B T_C)^-1  W p_vis  (text above eq. 12).
R_body_cam comes from `aerocommon.frames.camera_to_body_rotation` (the mount's azimuth and pitch).
Poses are telemetry samples in vehicle time; positions are interpolated linearly and
attitudes by slerp between the two samples around the frame's time. A frame older than the
buffer or newer than the last sample by more than `max_gap_s` has no pose: the detection is
rejected rather than placed with a stale attitude (a 10 deg/s yaw error of 0.1 s moves a point
at 3 m by 5 cm).
"""

from __future__ import annotations

import bisect
import math
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerocommon.frames import camera_to_body_rotation, quat_to_rotation
from gcs.perception.config import CameraConfig

__all__ = ["CameraExtrinsics", "PoseBuffer", "PoseUnavailableError", "slerp"]

Vec = NDArray[np.float64]


class PoseUnavailableError(LookupError):
    """No vehicle pose known close enough to the requested time."""


def slerp(q0: Vec, q1: Vec, s: float) -> Vec:
    """Spherical interpolation between unit (w, x, y, z) quaternions, s in [0, 1]."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:  # the shorter way round
        q1, dot = -q1, -dot
    if dot > 0.9995:  # nearly equal: normalised lerp is exact enough and avoids 0/0
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(dot)
    sin_t = math.sin(theta)
    return (math.sin((1.0 - s) * theta) * q0 + math.sin(s * theta) * q1) / sin_t


class PoseBuffer:
    """Recent vehicle poses (world ENU position, body FLU -> world ENU attitude) by vehicle time.

    Args:
        max_gap_s: largest distance [s] from a query time to the bracketing samples.
        max_len: samples kept (at 50 Hz telemetry, 256 is about 5 s).
    """

    def __init__(self, max_gap_s: float = 0.2, max_len: int = 256) -> None:
        self._max_gap_s = max_gap_s
        self._t: deque[float] = deque(maxlen=max_len)
        self._pos: deque[Vec] = deque(maxlen=max_len)
        self._q: deque[Vec] = deque(maxlen=max_len)

    def __len__(self) -> int:
        return len(self._t)

    def add(self, t_s: float, pos_enu_m: ArrayLike, q_world_body_wxyz: ArrayLike) -> None:
        """Append a telemetry pose; samples out of time order are dropped (late duplicates)."""
        if self._t and t_s <= self._t[-1]:
            return
        q = np.asarray(q_world_body_wxyz, dtype=float)
        self._t.append(float(t_s))
        self._pos.append(np.asarray(pos_enu_m, dtype=float).copy())
        self._q.append(q / np.linalg.norm(q))

    def at(self, t_s: float) -> tuple[Vec, Vec]:
        """(position ENU [m], unit quaternion wxyz) at vehicle time t_s.

        Raises:
            PoseUnavailableError: t_s before the first sample, more than max_gap_s after the last,
                or inside a telemetry gap longer than 2 * max_gap_s.
        """
        if not self._t:
            msg = f"vehicle pose at t={t_s:.3f} s: no telemetry pose received yet"
            raise PoseUnavailableError(msg)
        times = self._t
        i = bisect.bisect_right(times, t_s)
        if i == 0:
            msg = f"vehicle pose at t={t_s:.3f} s: older than the buffer (first {times[0]:.3f} s)"
            raise PoseUnavailableError(msg)
        if i == len(times):
            if t_s - times[-1] > self._max_gap_s:
                msg = (
                    f"vehicle pose at t={t_s:.3f} s: last pose is {t_s - times[-1]:.3f} s older "
                    f"(max {self._max_gap_s} s)"
                )
                raise PoseUnavailableError(msg)
            return self._pos[-1].copy(), self._q[-1].copy()  # hold the last pose for a short gap
        t0, t1 = times[i - 1], times[i]
        if t1 - t0 > 2.0 * self._max_gap_s:
            msg = f"vehicle pose at t={t_s:.3f} s: telemetry gap {t0:.3f}..{t1:.3f} s"
            raise PoseUnavailableError(msg)
        s = (t_s - t0) / (t1 - t0)
        pos = self._pos[i - 1] + s * (self._pos[i] - self._pos[i - 1])
        return pos, slerp(self._q[i - 1], self._q[i], s)


class CameraExtrinsics:
    """The camera's mount on the body: maps optical-frame points to world ENU and back."""

    def __init__(self, camera: CameraConfig) -> None:
        self.r_body_cam = camera_to_body_rotation(camera.mount_yaw_deg, camera.mount_pitch_down_deg)
        self.p_body_cam = np.asarray(camera.mount_pos_body_m, dtype=float)

    def cam_to_world(
        self, p_cam_m: ArrayLike, body_pos_enu_m: ArrayLike, q_world_body_wxyz: ArrayLike
    ) -> Vec:
        """World ENU point of an optical-frame point, for the given vehicle pose."""
        r_wb = quat_to_rotation(q_world_body_wxyz)
        p_body = self.p_body_cam + self.r_body_cam @ np.asarray(p_cam_m, dtype=float)
        p_world: Vec = np.asarray(body_pos_enu_m, dtype=float) + r_wb @ p_body
        return p_world

    def world_to_cam(
        self, p_world_m: ArrayLike, body_pos_enu_m: ArrayLike, q_world_body_wxyz: ArrayLike
    ) -> Vec:
        """Optical-frame point of a world ENU point: C p_vis = (W T_B  B T_C)^-1 W p_vis."""
        r_wb = quat_to_rotation(q_world_body_wxyz)
        p_body = r_wb.T @ (np.asarray(p_world_m, dtype=float) - np.asarray(body_pos_enu_m, dtype=float))
        p_cam: Vec = self.r_body_cam.T @ (p_body - self.p_body_cam)
        return p_cam
