"""Gripper-side decisions: steady state -> CLOSE (after (41)), and the grasp check after lift."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from aerocommon.constants import STANDARD_GRAVITY_M_S2

__all__ = ["GraspVerdict", "PayloadWeigher", "SteadyStateDetector", "WeighResult", "WindowedSteadyDetector"]


class SteadyStateDetector:
    """|e_f| < c_e1 and |de_f/dt| < c_e2, held for ``hold_s`` (on the filtered force)."""

    def __init__(self, c_e1_n: float, c_e2_n_s: float, hold_s: float) -> None:
        self.c_e1_n, self.c_e2_n_s, self.hold_s = c_e1_n, c_e2_n_s, hold_s
        self._since_t_s: float | None = None

    def reset(self) -> None:
        self._since_t_s = None

    def update(self, t_s: float, e_f_n: float, de_f_n_s: float) -> bool:
        """True once the condition has held for ``hold_s`` seconds up to ``t_s``."""
        if abs(e_f_n) < self.c_e1_n and abs(de_f_n_s) < self.c_e2_n_s:
            if self._since_t_s is None:
                self._since_t_s = t_s
            return t_s - self._since_t_s >= self.hold_s - 1e-9
        self._since_t_s = None
        return False


class WindowedSteadyDetector:
    """Steady on average: over the last ``window_s`` the force's mean is within ``c_e1_n`` of nominal
    and its spread below ``std_n``. Gusts keep the instantaneous test of (41)'s c_e1/c_e2 from ever
    holding for 0.2 s while the force is on target on average (docs/deviations.md)."""

    def __init__(self, c_e1_n: float, std_n: float, window_s: float) -> None:
        self.c_e1_n, self.std_n, self.window_s = c_e1_n, std_n, window_s
        self._samples: list[tuple[float, float]] = []

    def reset(self) -> None:
        self._samples = []

    def update(self, t_s: float, e_f_n: float) -> bool:
        """Add one force error sample [N]; True once a full window is steady on average."""
        self._samples.append((t_s, e_f_n))
        while self._samples and self._samples[0][0] < t_s - self.window_s:
            self._samples.pop(0)
        if not self._samples or t_s - self._samples[0][0] < 0.95 * self.window_s:
            return False
        e = [x for _, x in self._samples]
        mean = sum(e) / len(e)
        std = math.sqrt(sum((x - mean) ** 2 for x in e) / len(e))
        return abs(mean) < self.c_e1_n and std < self.std_n


class GraspVerdict(StrEnum):
    PENDING = "pending"
    HELD = "held"            # payload weight seen: grasp succeeded
    NOT_HELD = "not_held"    # no weight after lift: retry or abort (the mission FSM decides)


@dataclass(frozen=True, slots=True)
class WeighResult:
    verdict: GraspVerdict
    payload_mass_kg: float   # -mean(f_m) / g0 over the window (0 when not held)
    mean_force_n: float      # mean load-cell reading over the window [N] (NaN while no samples)


class PayloadWeigher:
    """Decides grasp success from the load cell after lift: a hanging payload reads negative.

    Call ``start`` when the lift begins; samples in the first ``settle_s`` (lift acceleration) are
    ignored, then ``window_s`` of samples are averaged and compared with ``min_weight_n``.
    """

    def __init__(self, min_weight_n: float, window_s: float, settle_s: float = 0.3,
                 g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.min_weight_n, self.window_s, self.settle_s, self.g0 = min_weight_n, window_s, settle_s, g0_m_s2
        self._t0_s: float | None = None
        self._sum = 0.0
        self._n = 0
        self.result = WeighResult(GraspVerdict.PENDING, 0.0, math.nan)

    def start(self, t_s: float) -> None:
        self._t0_s, self._sum, self._n = t_s, 0.0, 0
        self.result = WeighResult(GraspVerdict.PENDING, 0.0, math.nan)

    def update(self, t_s: float, f_m_n: float) -> WeighResult:
        if self._t0_s is None:
            msg = "PayloadWeigher.update: call start(t_s) when the lift begins"
            raise RuntimeError(msg)
        if self.result.verdict is not GraspVerdict.PENDING:
            return self.result
        age = t_s - self._t0_s
        if age >= self.settle_s and math.isfinite(f_m_n):
            self._sum += f_m_n
            self._n += 1
        if age >= self.settle_s + self.window_s and self._n > 0:
            mean = self._sum / self._n
            if -mean >= self.min_weight_n:
                self.result = WeighResult(GraspVerdict.HELD, -mean / self.g0, mean)
            else:
                self.result = WeighResult(GraspVerdict.NOT_HELD, 0.0, mean)
        return self.result
