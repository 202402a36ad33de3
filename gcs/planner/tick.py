"""One control tick as data: what the IO layer reads (`TickInputs`) and what the planner gives back (`TickOutput`).

The flight loop (`gcs.flight.flight`) runs, per tick on vehicle time (DESIGN.md "The tick as
one-way data")::

    inputs = feed.read()              # TickInputs: observation, stream stamps, camera frames
    out = supervisor.tick(inputs)     # TickOutput (gcs.planner.supervisor)
    executor.execute(out.commands)    # through the Vehicle
    outputs.write(out)                # signals.csv, detections.csv, the truth judge, the live view

Nothing calls back up: everything an observer needs is a value in `TickOutput`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aerocommon.types import Vec3
from gcs.perception import CameraFrame, DetectionRecord
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation

__all__ = ["MpcPrediction", "PerceivedFrame", "StreamStamps", "TickInputs", "TickOutput"]

_YIELDS = (AbortKind.PILOT_TAKEOVER, AbortKind.AUTOPILOT_FAILSAFE)


@dataclass(frozen=True, slots=True)
class StreamStamps:
    """Vehicle time of the newest sample of each stream [s] (NaN: none yet)."""

    position_t_s: float = math.nan
    attitude_t_s: float = math.nan
    force_t_s: float = math.nan
    camera_t_s: float = math.nan  # newest camera frame (NaN: no camera or none yet)


@dataclass(frozen=True, slots=True)
class TickInputs:
    """Everything the planner gets in one tick: the newest telemetry, how old each stream is, and the
    camera frames that arrived since the last tick (oldest first, on vehicle time)."""

    obs: Observation
    stamps: StreamStamps
    frames: tuple[CameraFrame, ...] = ()


@dataclass(frozen=True, slots=True)
class PerceivedFrame:
    """One camera frame, perception's records for it and the tracker's estimate right after it."""

    frame: CameraFrame
    records: tuple[DetectionRecord, ...]
    estimate_enu_m: Vec3 | None
    confirmed: bool


@dataclass(frozen=True, slots=True)
class MpcPrediction:
    """The MPC's predicted states x_0..x_N of a solve in this tick (rows: x, y, z ENU [m], yaw, velocities)."""

    t_s: float
    states: NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class TickOutput:
    """What one tick produced.

    Attributes:
        commands: to execute now, in order (setpoints at once, the rest with ack/retry).
        phase, zeta, done, abort_kind, abort_reason: the planner after the tick.
        wants_frames: whether the camera should stream (the payload can be in view).
        row: the signal-table row (gcs.flightlog.signals.COLUMNS); None when the planner did not tick
            (over, or the safety supervisor flew the tick itself).
        frames: the tick's camera frames with what perception made of them (detections.csv, live view).
        mpc: the MPC's prediction when it solved in this tick (live view).
        perceived: the observation perception got its pose from (camera recording); None when none.
    """

    commands: list[ev.Command]
    phase: Phase
    zeta: int
    done: bool
    abort_kind: AbortKind | None
    abort_reason: str | None
    wants_frames: bool
    row: dict[str, Any] | None = None
    frames: tuple[PerceivedFrame, ...] = ()
    mpc: MpcPrediction | None = None
    perceived: Observation | None = None

    @property
    def yielded(self) -> bool:
        """Someone else flies now (pilot, autopilot failsafe): nothing of ours may still be in flight."""
        return self.done and self.abort_kind in _YIELDS
