"""One velocity step on one axis, sans-IO: which setpoint to send at vehicle time t, and the records.

`gcs.sysid.fly` drives it from telemetry; a test drives it from a simulated plant. Its records go to
`gcs.sysid.fit.fit_records`, the fit of eq. (7).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs.sysid.fit import AXES, AxisFit, StepRecord, fit_records

__all__ = ["StepExperiment"]


@dataclass
class StepExperiment:
    """One velocity step on one axis, driven on vehicle time (sans-IO).

    The command is zero for ``pre_s`` after ``start(t)``, then ``amplitude`` on ``axis`` for
    ``hold_s``, then zero again for ``post_s`` (the vehicle brakes before the next axis).
    Body-frame (FLU heading frame) velocities in m/s, yaw rate in rad/s, counter-clockwise.
    """

    axis: str
    amplitude: float = 0.5
    pre_s: float = 1.5
    hold_s: float = 4.0
    post_s: float = 2.0
    t_start_s: float | None = None
    samples: list[StepRecord] = field(default_factory=list)  # (t, u, y)

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            msg = f"StepExperiment.axis: must be one of {AXES} (got {self.axis!r})"
            raise ValueError(msg)

    def start(self, t_s: float) -> None:
        self.t_start_s = t_s
        self.samples.clear()

    def _u(self, t_s: float) -> float:
        if self.t_start_s is None:
            return 0.0
        dt = t_s - self.t_start_s
        return self.amplitude if self.pre_s <= dt < self.pre_s + self.hold_s else 0.0

    def command(self, t_s: float) -> NDArray[np.float64]:
        """The setpoint (vx, vy, vz, yaw_rate) to send at t_s."""
        cmd = np.zeros(4)
        cmd[AXES.index(self.axis)] = self._u(t_s)
        return cmd

    def record(self, t_s: float, velocity_body: Sequence[float]) -> None:
        """Store a measurement (vx, vy, vz body FLU heading frame [m/s], yaw rate [rad/s]) during the step."""
        if self.t_start_s is None or t_s - self.t_start_s >= self.pre_s + self.hold_s:
            return
        self.samples.append((t_s, self._u(t_s), float(velocity_body[AXES.index(self.axis)])))

    def done(self, t_s: float) -> bool:
        return self.t_start_s is not None and t_s - self.t_start_s >= self.pre_s + self.hold_s + self.post_s

    def fit(self) -> AxisFit:
        """Eq. (7) on what was recorded (`IdentificationError` when it cannot be fitted)."""
        return fit_records(self.axis, self.samples)
