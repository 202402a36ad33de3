"""A load cell you can trust: tare in hover, a hover baseline, a noise-aware contact threshold, plausibility.

Theory of operation (sans-IO, vehicle time):
  ``start(t)``   the vehicle hovers free (membrane off the payload) for ``hover_s``. At 30 % of it
                 ``update`` asks once for the gripper's TARE (UG_GRIPPER_ACTION_TARE); over the last
                 half it averages the readings: that mean is the *baseline* the GCS subtracts (it also
                 catches a gripper that ignores TARE) and their spread sets the contact threshold.
  ``corrected``  reading minus the baseline: what contact detection (Remark 2), the force tracker and
                 the weigh step see.
  ``threshold``  delta of Remark 2 raised to 5 sigma of the low-passed noise, so a noisy cell does not
                 "touch" in free air.
  ``check``      a reading no contact can produce (beyond ``plausible_n``, or not finite) is never
                 a contact: it is skipped, and 5 in a row are a fault with a reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LoadCellTare", "TareStep"]

_FAULT_SAMPLES = 5  # implausible readings in a row that make a fault (50 ms at 100 Hz)


@dataclass(frozen=True, slots=True)
class TareStep:
    send_tare: bool    # send UG_GRIPPER_ACTION_TARE now (once per tare)
    done: bool         # the baseline is known: the final descent may start


class LoadCellTare:
    """Hover tare and baseline of the load cell; see the module docstring."""

    def __init__(self, hover_s: float, plausible_n: float, base_threshold_n: float,
                 filter_tau_s: float = 0.05, sample_period_s: float = 0.01) -> None:
        self.hover_s = hover_s
        self.plausible_n = plausible_n
        self.base_threshold_n = base_threshold_n
        # std of a first-order low-pass of white noise sampled every T: sigma sqrt(T / (2 tau))
        self._lp_factor = math.sqrt(sample_period_s / (2.0 * filter_tau_s))
        self.baseline_n = 0.0
        self.noise_std_n = 0.0
        self.tare_sent = False
        self._t0: float | None = None
        self._samples: list[float] = []
        self.done = hover_s <= 0.0
        self._bad_run = 0

    def start(self, t_s: float) -> None:
        """Begin a (re-)tare hover at ``t_s``; keeps the old baseline until the new one is known."""
        self._t0, self._samples, self.tare_sent = t_s, [], False
        self.done = self.hover_s <= 0.0

    def request(self) -> None:
        """Ask for a new tare at the next hover (after a release, on a retry)."""
        self._t0, self._samples, self.tare_sent = None, [], False
        self.done = self.hover_s <= 0.0

    @property
    def active(self) -> bool:
        return self._t0 is not None and not self.done

    def update(self, t_s: float, force_n: float | None) -> TareStep:
        """One tick in the hover; ``force_n`` is a new raw reading or None."""
        if self.done or self._t0 is None:
            return TareStep(False, True)
        age = t_s - self._t0
        send = False
        if not self.tare_sent and age >= 0.3 * self.hover_s:
            self.tare_sent = send = True
        elif self.tare_sent and age >= 0.5 * self.hover_s and force_n is not None and math.isfinite(force_n):
            self._samples.append(force_n)
        if age >= self.hover_s and self._samples:
            n = len(self._samples)
            mean = sum(self._samples) / n
            var = sum((f - mean) ** 2 for f in self._samples) / max(n - 1, 1)
            self.baseline_n, self.noise_std_n = mean, math.sqrt(var)
            self.done = True
        return TareStep(send, self.done)

    def corrected(self, force_n: float) -> float:
        return force_n - self.baseline_n

    @property
    def threshold_n(self) -> float:
        """Remark 2's delta for this cell: the configured one, or 5 sigma of the filtered noise."""
        return max(self.base_threshold_n, 5.0 * self.noise_std_n * self._lp_factor)

    def implausible(self, force_n: float) -> str | None:
        """Why this (raw) reading cannot be physical, or None (stateless; see ``check``)."""
        if not math.isfinite(force_n):
            return f"reading {force_n!r} is not finite"
        if abs(force_n) > self.plausible_n:
            return f"reading {force_n:.2f} N beyond the plausible +-{self.plausible_n:.1f} N"
        return None

    def check(self, force_n: float) -> tuple[bool, str | None]:
        """(use this sample, fault reason). An implausible sample is skipped; ``_FAULT_SAMPLES`` in a
        row are a fault (an impact spikes for a sample or two, a broken cell stays wrong)."""
        bad = self.implausible(force_n)
        if bad is None:
            self._bad_run = 0
            return True, None
        self._bad_run += 1
        if self._bad_run >= _FAULT_SAMPLES:
            return False, f"{bad} for {self._bad_run} samples in a row"
        return False, None
