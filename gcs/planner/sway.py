"""Beside an obstacle the hover's margin grows with the sway the wind causes (issue 27), sans-IO.

The hull may come no closer to an obstacle ellipse than the hull radius (the check at approach,
`Guidance.descent_blocked`). That holds for the point the vehicle is asked to hold, not for the
vehicle: in wind and gusts it sways around the hold point. `SwayMeter` measures that sway where it
matters, in the low-level hover before the final descent: the RMS of the estimate's xy about its own
mean over the last `window_s`. `hover_hold` then keeps `SWAY_SIGMAS` of it as a margin on top
of the hull: when the payload leaves less, the hold point moves that much away from the nearest
obstacle (along the clearance's gradient), and the final descent waits until the shortfall is within
what the membrane tolerates off centre (`OFF_CENTRE_OK_M`), a lull; the descend handler refuses the
payload (`payload_unreachable`, with the numbers) when none comes within its lull wait.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["HOLD_SLEW_M_S", "MAX_SHIFT_M", "OFF_CENTRE_OK_M", "SWAY_SIGMAS", "HoverHold", "SwayMeter", "away_from_obstacles", "hover_hold", "slewed"]

SWAY_SIGMAS = 3.0  # the margin is 3 sigma of the measured sway: ~0.3 % of the samples beyond it (Gaussian)
OFF_CENTRE_OK_M = 0.02  # the final descent may start this far off the payload's centre (as `_CENTRED_M`)
MAX_SHIFT_M = 0.15  # the hold point moves at most this far off the payload (beyond, the payload is refused anyway)
HOLD_SLEW_M_S = 0.05  # ... and that slowly (the xy cascade follows it within ~2 cm of lag)
_GRADIENT_STEP_M = 0.01  # finite difference of the clearance field


class SwayMeter:
    """The vehicle's sway [m]: the RMS of its xy error from the hold point about that error's own mean,
    over the last `window_s` of vehicle time (None until half of it is filled).

    About the mean: a steady offset (the wind the integrator has not yet learnt, the lag behind a hold
    point that moves) is not sway. The hold point moves with the margin the sway asks for, slowly
    (`HOLD_SLEW_M_S`), so its move stays in that mean instead of feeding the margin.
    """

    def __init__(self, window_s: float = 3.0) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float, float]] = deque()  # (t_s, x, y)
        self._t0: float | None = None

    def reset(self) -> None:
        self._samples.clear()
        self._t0 = None

    def add(self, t_s: float, xy_m: tuple[float, float]) -> None:
        """One sample of the xy error (vehicle minus hold point) [m]."""
        if self._t0 is None:
            self._t0 = t_s
        self._samples.append((t_s, xy_m[0], xy_m[1]))
        while self._samples and self._samples[0][0] < t_s - self.window_s:
            self._samples.popleft()

    def rms(self, t_s: float) -> float | None:
        n = len(self._samples)
        if self._t0 is None or t_s - self._t0 < 0.5 * self.window_s or n == 0:
            return None
        mx = sum(p[1] for p in self._samples) / n
        my = sum(p[2] for p in self._samples) / n
        return math.sqrt(sum((p[1] - mx) ** 2 + (p[2] - my) ** 2 for p in self._samples) / n)


@dataclass(frozen=True, slots=True)
class HoverHold:
    """Where to hold beside obstacles, and whether the final descent may start from there."""

    xy: tuple[float, float]  # the hold point (the payload's xy, or moved away from the nearest obstacle)
    clearance_m: float  # hull clearance at the payload's xy [m]
    need_m: float  # the margin the measured sway asks for on top of the hull [m]
    shift_m: float  # how far the hold point must move off the payload [m] (it moves at most `MAX_SHIFT_M`)

    @property
    def descent_ok(self) -> bool:
        """The membrane would land within `OFF_CENTRE_OK_M` of the payload's centre."""
        return self.shift_m <= OFF_CENTRE_OK_M


def hover_hold(target_xy: tuple[float, float], clearance_at: Callable[[tuple[float, float]], float],
               sway_rms_m: float | None) -> HoverHold:
    """The hover's hold point over `target_xy` with `SWAY_SIGMAS` x the sway kept clear of every obstacle."""
    have = clearance_at(target_xy)
    need = SWAY_SIGMAS * sway_rms_m if sway_rms_m is not None else 0.0
    short = need - have
    if not math.isfinite(have) or short <= 0.0:
        return HoverHold(target_xy, have, need, 0.0)
    away = away_from_obstacles(target_xy, clearance_at, min(short, MAX_SHIFT_M))
    if away is None:  # a saddle between two obstacles: no way out along the gradient
        return HoverHold(target_xy, have, need, math.inf)
    return HoverHold(away, have, need, short)


def away_from_obstacles(xy: tuple[float, float], clearance_at: Callable[[tuple[float, float]], float],
                        distance_m: float) -> tuple[float, float] | None:
    """`xy` moved `distance_m` up the clearance's gradient (away from the nearest obstacle); None on a saddle."""
    x, y = xy
    h = _GRADIENT_STEP_M
    gx = (clearance_at((x + h, y)) - clearance_at((x - h, y))) / (2 * h)
    gy = (clearance_at((x, y + h)) - clearance_at((x, y - h))) / (2 * h)
    n = math.hypot(gx, gy)
    if n < 1e-6 or not math.isfinite(n):
        return None
    return x + distance_m * gx / n, y + distance_m * gy / n


def slewed(current: tuple[float, float] | None, goal: tuple[float, float], dt_s: float) -> tuple[float, float]:
    """`current` moved towards `goal` by at most `HOLD_SLEW_M_S` x `dt_s` (None: `goal` at once)."""
    if current is None:
        return goal
    dx, dy = goal[0] - current[0], goal[1] - current[1]
    d, step = math.hypot(dx, dy), HOLD_SLEW_M_S * max(dt_s, 0.0)
    if d <= step:
        return goal
    return current[0] + dx * step / d, current[1] + dy * step / d
