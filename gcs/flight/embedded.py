"""The GCS's view of an embedded simulator: what `gcs.flight.app` needs from it, as protocols.

The GCS never imports the simulator. The composition root (`gcs.composition`) builds the bundled
simulator next to the GCS and hands the app an `EmbeddedSimFactory`; the app starts what it makes
(`EmbeddedSim`), connects to its MAVLink and camera stream like to any vehicle, and reads its
`TruthSource` only to judge the run. Control never reads truth (DESIGN.md): `TruthJudge`, an
observer of the ticks, gives the log its payload columns and the summary its simulator-truth
figures, nothing else.
"""

from __future__ import annotations

import math
from typing import Protocol

from aerocommon.types import Vec3
from gcs.planner.stats import RunStats

__all__ = ["EmbeddedSim", "EmbeddedSimFactory", "TruthJudge", "TruthSource"]


class TruthSource(Protocol):
    """Simulator ground truth of a running simulation (for judging a run, never for control)."""

    @property
    def payload_enabled(self) -> bool:
        """A payload is simulated."""
        ...

    @property
    def payload_placed_m(self) -> Vec3:
        """Where the world file put the payload: bottom centre, ENU [m]."""
        ...

    @property
    def payload_height_m(self) -> float: ...

    def payload_position_m(self) -> Vec3:
        """The payload's current position, ENU [m]."""
        ...

    def touching_free_payload(self) -> bool:
        """The membrane penetrates something while the payload is not attached."""
        ...

    def vertical_speed_m_s(self) -> float:
        """|v_z| of the vehicle now [m/s]."""
        ...

    def vehicle_position_m(self) -> Vec3:
        """The vehicle's true position, ENU [m] (the log's truth columns, beside the estimate it flew on)."""
        ...

    @property
    def collisions(self) -> int:
        """Hull contacts with the world's solids so far."""
        ...

    @property
    def min_clearance_m(self) -> float:
        """Smallest hull-to-solid distance so far [m] (inf when never measured)."""
        ...


class EmbeddedSim(Protocol):
    """A simulator running in the GCS's process."""

    async def start(self) -> None: ...

    async def aclose(self) -> None: ...

    @property
    def camera_port(self) -> int | None:
        """TCP port of its camera stream on 127.0.0.1 (None: no camera)."""
        ...

    @property
    def truth(self) -> TruthSource | None:
        """Ground truth while it runs (None before start and after close)."""
        ...

    def companion_ns(self) -> int:
        """The simulated companion computer's clock now [ns] (its camera stamps frames with it;
        the GCS's TIMESYNC maps it to vehicle time)."""
        ...


class EmbeddedSimFactory(Protocol):
    """Builds the embedded simulator for one run; it sends MAVLink to `send_to` (a link URL)."""

    def __call__(self, *, send_to: str, lockstep: bool, speed: float, seed: int) -> EmbeddedSim: ...


class TruthJudge:
    """Simulator-truth figures of a run: the log's payload columns and the summary's truth metrics."""

    def __init__(self, sim: EmbeddedSim) -> None:
        self._sim = sim
        self.contact_speed_m_s: float | None = None  # at the first touch of the payload (truth)

    def observe(self, force_mode: bool) -> dict[str, float]:
        """One tick: the payload's truth position as signal-table columns; notes the speed at first touch."""
        truth = self._sim.truth
        if truth is None:
            return {}
        vx, vy, vz = truth.vehicle_position_m()
        row = {"true_x_m": vx, "true_y_m": vy, "true_z_m": vz}
        if not truth.payload_enabled:
            return row
        px, py, pz = truth.payload_position_m()
        # first touch in force mode: the payload, not the ground at home
        if self.contact_speed_m_s is None and force_mode and truth.touching_free_payload():
            self.contact_speed_m_s = truth.vertical_speed_m_s()
        return {**row, "payload_x_m": px, "payload_y_m": py, "payload_z_m": pz}

    def judge(self, st: RunStats, prior_m: Vec3, estimate_m: Vec3 | None) -> None:
        """Overwrite `st`'s truth figures (prior and estimate errors, final payload xy, contact speed,
        collisions, clearance); `estimate_m` is the confirmed perception estimate at contact, if any."""
        truth = self._sim.truth
        if truth is None:
            return
        if truth.payload_enabled:
            bottom = truth.payload_placed_m
            st.payload_prior_error_m = math.dist(bottom[:2], prior_m[:2])
            px, py, _ = truth.payload_position_m()
            if st.released_xy_m is not None:
                st.payload_final_xy_m = (px, py)
            if estimate_m is not None:
                centre = (bottom[0], bottom[1], bottom[2] + 0.5 * truth.payload_height_m)
                st.payload_estimate_error_m = math.dist(estimate_m, centre)
            if self.contact_speed_m_s is not None:
                st.contact_speed_m_s = self.contact_speed_m_s
        st.collisions = int(truth.collisions)
        if math.isfinite(truth.min_clearance_m):
            st.min_clearance_m = float(truth.min_clearance_m)
