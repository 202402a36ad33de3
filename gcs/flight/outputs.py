"""The observers of each tick's output: the signal table, the truth judge, the camera's logs, the live view.

`FlightOutputs.write(out)` is the last step of a control tick (after the executor): it writes the
planner's row to `signals.csv` with the truth judge's payload columns (simulator only), lets the
camera log the perceived frames (`detections.csv`, the recording) and pushes row, frames and the MPC's
prediction to the live view, if one watches. Observers only read the `TickOutput`; none calls back.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gcs.flight.camera import FlightCamera
from gcs.flight.embedded import TruthJudge
from gcs.flightlog.signals import SignalWriter
from gcs.perception import CameraFrame, DetectionRecord
from gcs.planner.observation import PreflightReport
from gcs.planner.tick import TickOutput

__all__ = ["FlightOutputs", "TickView"]


class TickView(Protocol):
    """What a flight shows a live view (`gcs.view.live.LiveView` is one); each call O(1) on the hot path."""

    def row(self, row: Mapping[str, Any], abort_reason: str | None = None) -> None: ...

    def frame(self, frame: CameraFrame, records: Sequence[DetectionRecord] = ()) -> None: ...

    def mpc(self, t_s: float, predicted_states: NDArray[np.float64]) -> None: ...

    def preflight(self, report: PreflightReport, verdict: str | None = None) -> None: ...

    def event(self, record: Mapping[str, Any]) -> None:
        """One events.jsonl record as it is written (gcs.flight.event_log: STATUSTEXT, modes, acks)."""
        ...


class FlightOutputs:
    """Signals, judge, camera logs and the live view of one flight (`judge` and `view` are set when known)."""

    def __init__(self, signals: SignalWriter, camera: FlightCamera) -> None:
        self.signals = signals
        self._camera = camera
        self.judge: TruthJudge | None = None
        self.view: TickView | None = None

    def write(self, out: TickOutput) -> None:
        self._camera.observe(out)
        view = self.view
        if out.row is not None:
            row = out.row if self.judge is None else {**out.row, **self.judge.observe(force_mode=out.zeta == 1)}
            self.signals.write(row)
            if view is not None:
                view.row(row, out.abort_reason)
        if view is not None:
            for pf in out.frames:
                view.frame(pf.frame, pf.records)
            if out.mpc is not None:
                view.mpc(out.mpc.t_s, out.mpc.states)

    def close(self) -> None:
        self.signals.close()
