"""Load-cell signal handling: health (NaN, stale), low-pass/derivative, contact detection (Remark 2)."""

from __future__ import annotations

import math

__all__ = ["ContactDetector", "ForceFilter", "LoadCellMonitor"]


class LoadCellMonitor:
    """Tracks the freshness and validity of the load-cell stream.

    ``check(t_s)`` returns None when healthy, else a reason naming the rule and the value.
    """

    def __init__(self, stale_timeout_s: float) -> None:
        self.stale_timeout_s = stale_timeout_s
        self.last_sample_t_s: float | None = None
        self.last_valid_n: float | None = None
        self._bad: str | None = None

    def reset(self, t_s: float) -> None:
        """Start watching at ``t_s`` (a stream that never arrives goes stale from here)."""
        self.last_sample_t_s = t_s
        self._bad = None

    def sample(self, t_s: float, force_n: float) -> None:
        self.last_sample_t_s = t_s
        if math.isfinite(force_n):
            self.last_valid_n = force_n
        else:
            self._bad = f"load cell reading is not finite (got {force_n!r} at t = {t_s:.3f} s)"

    def check(self, t_s: float) -> str | None:
        if self._bad is not None:
            return self._bad
        if self.last_sample_t_s is None:
            return None
        age = t_s - self.last_sample_t_s
        if age > self.stale_timeout_s + 1e-9:
            return (f"load cell stale: no status for {age:.3f} s (limit {self.stale_timeout_s:.3f} s) "
                    f"at t = {t_s:.3f} s")
        return None


class ForceFilter:
    """First-order low-pass of f_m and of its derivative (exact discretisation per sample)."""

    def __init__(self, tau_s: float) -> None:
        self.tau_s = tau_s
        self.value_n: float | None = None
        self.rate_n_s = 0.0
        self._t_s: float | None = None

    def reset(self) -> None:
        self.value_n = None
        self.rate_n_s = 0.0
        self._t_s = None

    def update(self, t_s: float, force_n: float) -> float:
        if self.value_n is None or self._t_s is None:
            self.value_n, self._t_s = force_n, t_s
            return force_n
        dt = t_s - self._t_s
        if dt <= 0.0:
            return self.value_n
        a = 1.0 - math.exp(-dt / self.tau_s)
        new = self.value_n + a * (force_n - self.value_n)
        self.rate_n_s += a * ((new - self.value_n) / dt - self.rate_n_s)
        self.value_n, self._t_s = new, t_s
        return new


class ContactDetector:
    """Remark 2: first contact when the (filtered) f_m > delta and df_m/dt > 0."""

    def __init__(self, threshold_n: float) -> None:
        self.threshold_n = threshold_n
        self.contact_t_s: float | None = None

    def reset(self) -> None:
        self.contact_t_s = None

    @property
    def in_contact(self) -> bool:
        return self.contact_t_s is not None

    def update(self, t_s: float, force_n: float, rate_n_s: float) -> bool:
        """Returns True at the sample where contact is first detected."""
        if self.contact_t_s is None and force_n > self.threshold_n and rate_n_s > 0.0:
            self.contact_t_s = t_s
            return True
        return False
