"""Perception: camera frames -> payload blob -> p_vis in world ENU, c_lock and a filtered estimate.

Typical use (sans-IO core; the frame source is the IO edge)::

    pipeline = PerceptionPipeline(PerceptionConfig(), prior_enu_m=mission_payload_xyz)
    pipeline.add_pose(t_s, pos_enu_m, q_world_body_wxyz)      # every telemetry pose
    records = pipeline.process(frame)                          # every camera frame
    pipeline.handle_timer(t_s)                                 # time passes (c_lock drops)
    pipeline.c_lock, pipeline.estimate_enu_m, pipeline.confirmed

Cameras (the IO edge): `FrameSource` (`frame_source`) is the protocol; `make_frame_source(parse_camera(text))`
(`sources`) builds the simulator stream, a replay or a RealSense (`realsense`). `recording` writes and reads
`--record-camera` recordings and `detections.csv` (`aerograsp replay` re-runs them: `gcs.flight.perception_replay`).
"""

from aerocommon.camera.wire import CameraFrame, FrameDecodeError, Intrinsics, decode_frame, encode_frame
from gcs.perception.config import BlobConfig, CameraConfig, PerceptionConfig, TrackerConfig
from gcs.perception.detector import Blob, BlobDetector
from gcs.perception.frame_source import CameraSourceError, FrameSource
from gcs.perception.pipeline import PerceptionPipeline
from gcs.perception.realsense import RealSenseSource, realsense_available
from gcs.perception.recording import CameraRecorder, DetectionLog
from gcs.perception.records import RECORD_FIELDS, DetectionRecord
from gcs.perception.sources import (
    FrameSourceConfig,
    ReplaySource,
    SimCameraSource,
    make_frame_source,
    parse_camera,
)
from gcs.perception.tracker import PayloadTracker
from gcs.perception.transform import CameraExtrinsics, PoseBuffer, PoseUnavailableError

__all__ = [
    "RECORD_FIELDS",
    "Blob",
    "BlobConfig",
    "BlobDetector",
    "CameraConfig",
    "CameraExtrinsics",
    "CameraFrame",
    "CameraRecorder",
    "CameraSourceError",
    "DetectionLog",
    "DetectionRecord",
    "FrameDecodeError",
    "FrameSource",
    "FrameSourceConfig",
    "Intrinsics",
    "PayloadTracker",
    "PerceptionConfig",
    "PerceptionPipeline",
    "PoseBuffer",
    "PoseUnavailableError",
    "RealSenseSource",
    "ReplaySource",
    "SimCameraSource",
    "TrackerConfig",
    "decode_frame",
    "encode_frame",
    "make_frame_source",
    "parse_camera",
    "realsense_available",
]
