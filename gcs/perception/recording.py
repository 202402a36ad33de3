"""Camera recordings: the frames a run used, the poses perception saw, and the detection log.

`aerograsp run --record-camera` writes into `LOG_DIR/camera/`:

    frames.csv        one row per frame: seq, t_us (vehicle time, after TIMESYNC), t_source_us (the
                      source's own stamp), intrinsics (w, h, fx, fy, cx, cy), depth_unit_m, poses
                      (how many poses perception had been fed before this frame), the image files
    rgb/NNNNNN.png    colour, lossless PNG (RGB8)
    depth/NNNNNN.png  depth, 16-bit PNG of counts (metres = count * depth_unit_m; 0 = invalid)
    poses.csv         every telemetry pose perception was fed: t_s, x, y, z, qw, qx, qy, qz

Floats are written with `repr`, so a replay feeds perception the same numbers in the same order and
reproduces the flight's detections exactly (`gcs.flight.perception_replay`, `aerograsp replay`). PNG is lossless: JPEG would
shift the colour threshold's edge pixels and a replay would no longer be identical.

`DetectionLog` writes `LOG_DIR/detections.csv` on every run with a camera: the pipeline's records
plus the tracker's estimate after each frame.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TextIO

import cv2
import numpy as np
from numpy.typing import NDArray

from aerocommon.camera.wire import DEPTH_UNIT_M, CameraFrame, Intrinsics
from gcs.perception.records import RECORD_FIELDS, DetectionRecord

__all__ = [
    "DETECTION_LOG_FIELDS",
    "CameraRecorder",
    "DetectionLog",
    "RecordedFrame",
    "depth_from_counts",
    "read_poses",
    "read_recording",
]

FRAME_FIELDS = ("seq", "t_us", "t_source_us", "width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px",
                "depth_unit_m", "poses", "rgb", "depth")
POSE_FIELDS = ("t_s", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")
DETECTION_LOG_FIELDS = (*RECORD_FIELDS, "est_x_m", "est_y_m", "est_z_m", "confirmed")


def depth_from_counts(counts: NDArray[np.uint16], unit_m: float) -> NDArray[np.float32]:
    """Depth [m] from u16 counts, exactly as the wire decoder computes it (0 stays 0 = invalid)."""
    return counts.astype(np.float32) * np.float32(unit_m)


def depth_to_counts(depth_m: NDArray[np.float32], unit_m: float = DEPTH_UNIT_M) -> NDArray[np.uint16]:
    """u16 counts of a depth image [m]; nan/inf and negatives become 0 (invalid), far ones saturate."""
    d = np.nan_to_num(depth_m, nan=0.0, posinf=0.0, neginf=0.0)
    counts: NDArray[np.uint16] = np.clip(np.rint(d / unit_m), 0, 65535).astype(np.uint16)
    return counts


@dataclass(frozen=True, slots=True)
class RecordedFrame:
    """One frame of a recording and how many poses perception had before it."""

    frame: CameraFrame
    poses_before: int
    t_source_us: int


class CameraRecorder:
    """Writes a camera recording (see the module docstring) into `directory`."""

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self.dir = Path(directory)
        (self.dir / "rgb").mkdir(parents=True, exist_ok=True)
        (self.dir / "depth").mkdir(parents=True, exist_ok=True)
        self._frames_fh = (self.dir / "frames.csv").open("w", newline="")
        self._poses_fh = (self.dir / "poses.csv").open("w", newline="")
        self._frames = csv.writer(self._frames_fh)
        self._poses = csv.writer(self._poses_fh)
        self._frames.writerow(FRAME_FIELDS)
        self._poses.writerow(POSE_FIELDS)
        self.frames_written = 0
        self.poses_written = 0

    def add_pose(self, t_s: float, pos: Sequence[float], q_wxyz: Sequence[float]) -> None:
        """Note one pose perception was fed."""
        self._poses.writerow([repr(float(v)) for v in (t_s, *pos, *q_wxyz)])
        self.poses_written += 1

    def write(self, frame: CameraFrame, t_source_us: int | None = None) -> None:
        """Write one frame (already on vehicle time) as perception is about to see it."""
        name = f"{self.frames_written:06d}.png"
        unit = DEPTH_UNIT_M  # the wire's and the D435's default unit: whole millimetres are kept exactly
        counts = depth_to_counts(frame.depth_m, unit)
        if not cv2.imwrite(str(self.dir / "rgb" / name), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)):
            msg = f"camera recording {self.dir}: cannot write rgb/{name}"
            raise OSError(msg)
        cv2.imwrite(str(self.dir / "depth" / name), counts)
        k = frame.intrinsics
        self._frames.writerow([frame.seq, frame.t_us, frame.t_us if t_source_us is None else t_source_us,
                               k.width_px, k.height_px, repr(k.fx_px), repr(k.fy_px), repr(k.cx_px),
                               repr(k.cy_px), repr(unit), self.poses_written, f"rgb/{name}", f"depth/{name}"])
        self.frames_written += 1

    def close(self) -> None:
        self._frames_fh.close()
        self._poses_fh.close()

    def __enter__(self) -> CameraRecorder:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


def recording_dir(path: str | os.PathLike[str]) -> Path:
    """The recording in `path`: the directory itself or its `camera/` (a log directory)."""
    p = Path(path)
    if (p / "frames.csv").is_file():
        return p
    if (p / "camera" / "frames.csv").is_file():
        return p / "camera"
    msg = f"camera replay {p}: no recording (frames.csv) there or in {p / 'camera'}"
    raise FileNotFoundError(msg)


def read_recording(path: str | os.PathLike[str]) -> Iterator[RecordedFrame]:
    """The frames of a recording (a recording directory or a log directory), oldest first.

    Raises:
        FileNotFoundError: no recording there, or an image file of it is missing.
    """
    d = recording_dir(path)
    with (d / "frames.csv").open(newline="") as fh:
        for row in csv.DictReader(fh):
            bgr = cv2.imread(str(d / row["rgb"]), cv2.IMREAD_COLOR)
            counts = cv2.imread(str(d / row["depth"]), cv2.IMREAD_UNCHANGED)
            if bgr is None or counts is None:
                msg = f"camera replay {d}: cannot read {row['rgb']} / {row['depth']}"
                raise FileNotFoundError(msg)
            k = Intrinsics(int(row["width_px"]), int(row["height_px"]), float(row["fx_px"]), float(row["fy_px"]),
                           float(row["cx_px"]), float(row["cy_px"]))
            rgb = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
            depth = depth_from_counts(counts.astype(np.uint16), float(row["depth_unit_m"]))
            frame = CameraFrame(int(row["t_us"]), int(row["seq"]), k, rgb, depth)
            yield RecordedFrame(frame, int(row["poses"]), int(row["t_source_us"]))


def read_poses(path: str | os.PathLike[str]) -> list[tuple[float, tuple[float, float, float],
                                                         tuple[float, float, float, float]]]:
    """The poses of a recording: (t_s, position ENU, quaternion wxyz), in the order fed."""
    d = recording_dir(path)
    out = []
    with (d / "poses.csv").open(newline="") as fh:
        for row in csv.DictReader(fh):
            v = [float(row[f]) for f in POSE_FIELDS]
            out.append((v[0], (v[1], v[2], v[3]), (v[4], v[5], v[6], v[7])))
    return out


class DetectionLog:
    """`detections.csv`: one row per detection record, with the tracker's estimate after the frame."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fh: TextIO = self.path.open("w", newline="")
        self._w = csv.writer(self._fh)
        self._w.writerow(DETECTION_LOG_FIELDS)
        self.rows = 0

    def write(self, records: Sequence[DetectionRecord], estimate: Sequence[float] | None, confirmed: bool) -> None:
        est = [repr(float(v)) for v in estimate] if estimate is not None else ["nan"] * 3
        for r in records:
            self._w.writerow([*detection_row(r), *est, int(confirmed)])
            self.rows += 1

    def close(self) -> None:
        self._fh.close()


def detection_row(r: DetectionRecord) -> list[str]:
    """A record as the CSV's strings (floats by repr: exact)."""
    out = []
    for v in r.as_row().values():
        out.append(str(int(v)) if isinstance(v, bool) else repr(v) if isinstance(v, float) else str(v))
    return out


def read_detection_log(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a `detections.csv`."""
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))
