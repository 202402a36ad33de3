"""Load cell between the membrane and the body (sans-IO).

Sign: compression positive (the membrane pressed on something), tension negative (a hanging payload
reads ``-m g``). Sampled at ``rate_hz`` with a zero-order hold in between, plus white noise and a bias
from the config; ``tare()`` zeroes the mean of the last ``_TARE_SAMPLES`` raw samples (it removes the
bias and any static load).
"""

from __future__ import annotations

import math

import numpy as np

from hil_sim.config.sim import LoadCellConfig

__all__ = ["LoadCell"]

_TARE_SAMPLES = 10  # 0.1 s at 100 Hz


class LoadCell:
    """A noisy, biased, sampled force sensor.

    Args:
        config: rate, noise and bias.
        rng: seeded generator for the noise (deterministic runs).
    """

    def __init__(self, config: LoadCellConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._period_s = 1.0 / config.rate_hz
        self._next_t_s = 0.0
        self._offset_n = 0.0
        self._raw_n = config.bias_n  # last sample before the tare offset
        self.reading_n = config.bias_n
        self.sample_t_s = 0.0
        self.samples = 0
        self._noise = list(rng.normal(0.0, 1.0, 1024)) if config.noise_std_n > 0.0 else []
        self._k = 0
        self._recent: list[float] = []

    def update(self, t_s: float, true_force_n: float) -> bool:
        """Feed the true force at time ``t_s``; returns True when a new sample was taken."""
        if t_s + 1e-12 < self._next_t_s:
            return False
        if not math.isfinite(true_force_n):
            msg = f"LoadCell.update: true_force_n must be finite (got {true_force_n!r})"
            raise ValueError(msg)
        noise = 0.0
        if self._noise:
            if self._k >= len(self._noise):
                self._noise = list(self._rng.normal(0.0, 1.0, 1024))
                self._k = 0
            noise = self.config.noise_std_n * self._noise[self._k]
            self._k += 1
        self._raw_n = true_force_n + self.config.bias_n + noise
        self._recent.append(self._raw_n)
        if len(self._recent) > _TARE_SAMPLES:
            del self._recent[0]
        self.reading_n = self._raw_n - self._offset_n
        self.sample_t_s = t_s
        self.samples += 1
        self._next_t_s = max(self._next_t_s + self._period_s, t_s)
        return True

    def tare(self) -> None:
        """Zero the reading at the mean of the recent raw samples (removes bias and static load)."""
        recent = self._recent or [self._raw_n]
        self._offset_n = sum(recent) / len(recent)
        self.reading_n = self._raw_n - self._offset_n
