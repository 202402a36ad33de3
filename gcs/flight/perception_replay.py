"""`aerograsp replay LOG_DIR`: re-run perception on a flight recorded with `run --record-camera`.

The recording (`LOG_DIR/camera/`, `gcs.perception.recording`) holds every frame perception saw and
every pose it was fed, in order; the mission (`LOG_DIR/mission.yaml`) gives the detector, tracker
and prior. `replay_recording` feeds a fresh `PerceptionPipeline` the same inputs in the same order,
so on the same code its records equal the flight's `detections.csv` exactly. `main` prints, per
frame, the detection and world estimate next to what the flight logged, and exits 0 when all
match, 1 when some differ (perception changed since the flight), 2 for a log it cannot read.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from numpy.typing import ArrayLike

from aerocommon.constants import ExitCode
from gcs.perception.config import PerceptionConfig
from gcs.perception.pipeline import PerceptionPipeline
from gcs.perception.recording import (
    DETECTION_LOG_FIELDS,
    detection_row,
    read_detection_log,
    read_poses,
    read_recording,
)
from gcs.perception.records import DetectionRecord

__all__ = ["ReplayedFrame", "main", "replay_recording"]


@dataclass(frozen=True, slots=True)
class ReplayedFrame:
    """Perception's records for one recorded frame and the tracker's estimate after it."""

    seq: int
    t_s: float
    records: list[DetectionRecord]
    estimate_enu_m: tuple[float, float, float] | None
    confirmed: bool

    def rows(self) -> list[list[str]]:
        """As `detections.csv` rows (strings, floats by repr)."""
        est = [repr(v) for v in self.estimate_enu_m] if self.estimate_enu_m is not None else ["nan"] * 3
        return [[*detection_row(r), *est, str(int(self.confirmed))] for r in self.records]


def replay_recording(recording: str | Path, cfg: PerceptionConfig,
                     prior_enu_m: ArrayLike | None) -> Iterator[ReplayedFrame]:
    """Feed a recording's poses and frames to a new pipeline in the flight's order."""
    pipeline = PerceptionPipeline(cfg, prior_enu_m=prior_enu_m)
    poses = read_poses(recording)
    fed = 0
    for rec in read_recording(recording):
        while fed < min(rec.poses_before, len(poses)):
            t_s, pos, q = poses[fed]
            pipeline.add_pose(t_s, pos, q)  # as MissionRunner.step: the pose, then time passes
            pipeline.handle_timer(t_s)
            fed += 1
        records = pipeline.process(rec.frame)
        est = pipeline.estimate_enu_m
        yield ReplayedFrame(rec.frame.seq, rec.frame.t_s, records,
                            None if est is None else (float(est[0]), float(est[1]), float(est[2])),
                            pipeline.confirmed)


def _fmt(row: dict[str, str]) -> str:
    def f(key: str, nd: int = 3) -> str:
        v = float(row[key])
        return "   nan" if math.isnan(v) else f"{v:.{nd}f}"

    blob = "no blob" if row["reason"] == "no blob" else (
        f"({f('u_px', 1)},{f('v_px', 1)}) d={f('depth_m')} p=({f('x_m')},{f('y_m')},{f('z_m')}) "
        f"{'ok' if row['accepted'] == '1' else row['reason']}")
    return f"{blob} est=({f('est_x_m')},{f('est_y_m')},{f('est_z_m')}) c_lock={row['c_lock']}"


def main(args: argparse.Namespace) -> int:
    """`aerograsp replay LOG_DIR`."""
    from gcs.mission.errors import MissionFileError
    from gcs.mission.schema import load_mission
    from gcs.planner.build import perception_config  # the mission layer: only for the command

    log_dir = Path(args.log_dir)
    try:
        mission = load_mission(log_dir / "mission.yaml")
        logged = read_detection_log(log_dir / "detections.csv")
        px, py, pz = mission.payload.position_m
        frames = list(replay_recording(log_dir, perception_config(mission), (px, py, pz - 0.5 * mission.payload.size_m[1])))
    except (MissionFileError, FileNotFoundError, OSError, ValueError, KeyError) as exc:
        print(f"aerograsp replay {log_dir}: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    fields = DETECTION_LOG_FIELDS
    k = same = 0
    for fr in frames:
        for row in fr.rows():
            got = dict(zip(fields, row, strict=True))
            want = logged[k] if k < len(logged) else None
            k += 1
            ok = want is not None and all(want[c] == got[c] for c in fields)
            same += ok
            print(f"frame {fr.seq:5d} t={fr.t_s:8.3f}  replay: {_fmt(got)}")
            print(f"{'':20s}logged: {_fmt(want) if want is not None else '(none)'}  {'same' if ok else 'DIFFERENT'}")
    extra = len(logged) - k
    print(f"{same} of {k} detection rows identical to the flight's log"
          + (f"; {extra} logged rows not replayed" if extra > 0 else ""))
    return ExitCode.OK if same == k and extra <= 0 else ExitCode.FAILED
