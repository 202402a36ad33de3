"""The perception pipeline: frame -> blobs -> p_vis in world ENU -> tracker, plus log records.

Sans-IO: the caller feeds telemetry poses (`add_pose`) and frames (`process`), both stamped
with vehicle time, and lets time pass with `handle_timer` so c_lock drops when frames stop.
The payload is one object, so at most one blob per frame is offered to the tracker: the one
nearest the current estimate (or the largest when there is none); other accepted blobs are
logged as "not chosen".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerocommon.camera.wire import CameraFrame
from gcs.perception.config import PerceptionConfig
from gcs.perception.detector import Blob, BlobDetector
from gcs.perception.records import DetectionRecord
from gcs.perception.tracker import PayloadTracker
from gcs.perception.transform import CameraExtrinsics, PoseBuffer, PoseUnavailableError

__all__ = ["PerceptionPipeline"]

REASON_NO_BLOB = "no blob"
REASON_NO_POSE = "no pose"
REASON_GATED = "gated out"
REASON_NOT_CHOSEN = "not chosen"


class PerceptionPipeline:
    """Detector, transform and tracker in one object the mission drives.

    Args:
        cfg: camera, blob and tracker settings.
        prior_enu_m: the mission's rough payload position (world ENU [m]), or None.
    """

    def __init__(self, cfg: PerceptionConfig, prior_enu_m: ArrayLike | None = None) -> None:
        self.cfg = cfg
        self.detector = BlobDetector(cfg.blob)
        self.extrinsics = CameraExtrinsics(cfg.camera)
        self.poses = PoseBuffer(max_gap_s=cfg.max_pose_age_s)
        self.tracker = PayloadTracker(cfg.tracker, prior_enu_m)

    # -- delegation for the mission and the MPC -------------------------------------------------
    @property
    def c_lock(self) -> int:
        """1 while the payload is tracked (eq. 18)."""
        return self.tracker.c_lock

    @property
    def confirmed(self) -> bool:
        """True once `estimate_enu_m` should replace the mission's rough payload position."""
        return self.tracker.confirmed

    @property
    def estimate_enu_m(self) -> NDArray[np.float64] | None:
        """Filtered payload position, world ENU [m]."""
        return self.tracker.estimate_enu_m

    def get_timer(self) -> float | None:
        """Vehicle time [s] at which c_lock would drop, or None."""
        return self.tracker.get_timer()

    def handle_timer(self, t_s: float) -> None:
        """Let vehicle time pass to t_s."""
        self.tracker.handle_timer(t_s)

    # -- inputs -----------------------------------------------------------------------------------
    def add_pose(self, t_s: float, pos_enu_m: ArrayLike, q_world_body_wxyz: ArrayLike) -> None:
        """Feed one telemetry pose (vehicle time [s], world ENU [m], body FLU -> ENU quaternion wxyz)."""
        self.poses.add(t_s, pos_enu_m, q_world_body_wxyz)

    def process(self, frame: CameraFrame) -> list[DetectionRecord]:
        """Detect, place and track the payload in one frame; returns the log records for it."""
        t_s = frame.t_s
        self.tracker.handle_timer(t_s)
        blobs = self.detector.detect(frame)
        if not blobs:
            return [DetectionRecord(t_s, frame.seq, reason=REASON_NO_BLOB, c_lock=self.tracker.c_lock)]
        try:
            pos, q = self.poses.at(t_s)
        except PoseUnavailableError:
            return [self._record(frame, b, None, False, b.reject_reason or REASON_NO_POSE) for b in blobs]
        world = {
            id(b): self.extrinsics.cam_to_world(b.p_cam_m, pos, q) for b in blobs if b.p_cam_m is not None
        }
        chosen = self._choose([b for b in blobs if b.accepted], world)
        records = []
        for b in blobs:
            p_w = world.get(id(b))
            if b is chosen and p_w is not None and b.p_cam_m is not None:
                ok = self.tracker.update(t_s, p_w, float(np.linalg.norm(b.p_cam_m)))
                records.append(self._record(frame, b, p_w, ok, "" if ok else REASON_GATED))
            else:
                records.append(self._record(frame, b, p_w, False, b.reject_reason or REASON_NOT_CHOSEN))
        return records

    def _choose(self, accepted: list[Blob], world: dict[int, NDArray[np.float64]]) -> Blob | None:
        if not accepted:
            return None
        est = self.tracker.estimate_enu_m
        if est is None:
            return accepted[0]  # largest
        return min(accepted, key=lambda b: float(np.linalg.norm(world[id(b)] - est)))

    def _record(
        self, frame: CameraFrame, b: Blob, p_w: NDArray[np.float64] | None, ok: bool, reason: str
    ) -> DetectionRecord:
        x, y, z = (float(c) for c in p_w) if p_w is not None else (np.nan, np.nan, np.nan)
        return DetectionRecord(
            frame.t_s,
            frame.seq,
            b.u_px,
            b.v_px,
            b.area_px,
            b.depth_m,
            x,
            y,
            z,
            ok,
            reason,
            self.tracker.c_lock,
        )
