"""Search for a payload the camera did not see at its estimated position (sans-IO, issue 25).

The payload can be anywhere in the disc its stated uncertainty plus the vehicle's own position error
(the estimator's accuracy at preflight, 2 sigma) leave open around the estimate. `plan_search` covers
that disc with aim points on rings one camera footprint apart (the centre first, then outwards); each
aim point is looked at from a stand-off point (the approach's own geometry: the same distance and
direction from the aim point as the approach's stand-off from the estimate), so the MPC flies a
parallel-shifted pattern at cruise altitude, camera on the aim point. A stand-off without
`min_clear_m` of hull clearance to the mission's obstacles is skipped (and counted).

`Search` walks the plan: fly to the stand-off, look for `dwell_s`, next; after the mission's time
budget or the last point it is exhausted and `report` says what was searched.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["Search", "SearchPlan", "plan_search"]

XY = tuple[float, float]


@dataclass(frozen=True, slots=True)
class SearchPlan:
    """Aim points (what the camera looks at) and the stand-offs it looks from, in search order."""

    centre: XY
    radius_m: float
    aims: tuple[XY, ...]
    standoffs: tuple[XY, ...]
    skipped: int  # aim points whose stand-off is too close to an obstacle


def plan_search(centre: XY, radius_m: float, offset: XY, spacing_m: float, clearance: Callable[[XY], float],
                min_clear_m: float) -> SearchPlan:
    """Rings of aim points `spacing_m` apart covering the disc; `offset` = stand-off minus aim point."""
    if not (radius_m >= 0.0 and spacing_m > 0.0):
        msg = f"plan_search: need radius >= 0 and spacing > 0 (got {radius_m}, {spacing_m})"
        raise ValueError(msg)
    aims: list[XY] = [centre]
    rings = math.ceil(max(radius_m - 0.5 * spacing_m, 0.0) / spacing_m)
    for k in range(1, rings + 1):
        r = min(k * spacing_m, radius_m)
        n = max(6, math.ceil(2.0 * math.pi * r / spacing_m))
        phase = 0.5 * k * 2.0 * math.pi / n  # stagger the rings
        aims += [(centre[0] + r * math.cos(phase + 2.0 * math.pi * j / n),
                  centre[1] + r * math.sin(phase + 2.0 * math.pi * j / n)) for j in range(n)]
    kept_aims, standoffs = [], []
    for a in aims:
        s = (a[0] + offset[0], a[1] + offset[1])
        if clearance(s) >= min_clear_m:
            kept_aims.append(a)
            standoffs.append(s)
    return SearchPlan(centre, radius_m, tuple(kept_aims), tuple(standoffs), len(aims) - len(kept_aims))


@dataclass(slots=True)
class Search:
    """The walk over a plan: which point, since when, and when the budget ends."""

    plan: SearchPlan
    t0_s: float
    budget_s: float
    dwell_s: float = 1.5
    arrive_m: float = 0.3
    index: int = 0
    arrived_t_s: float | None = None
    looked: list[XY] = field(default_factory=list)

    def step(self, t_s: float, position_xy: XY, speed_m_s: float) -> tuple[XY, XY] | None:
        """(stand-off to fly to, aim point to look at) now, or None once exhausted."""
        if self.exhausted(t_s):
            return None
        s, a = self.plan.standoffs[self.index], self.plan.aims[self.index]
        if self.arrived_t_s is None and math.dist(position_xy, s) < self.arrive_m and speed_m_s < 0.2:
            self.arrived_t_s = t_s
        if self.arrived_t_s is not None and t_s - self.arrived_t_s >= self.dwell_s:
            self.looked.append(a)
            self.index += 1
            self.arrived_t_s = None
            if self.exhausted(t_s):
                return None
            s, a = self.plan.standoffs[self.index], self.plan.aims[self.index]
        return s, a

    def exhausted(self, t_s: float) -> bool:
        return self.index >= len(self.plan.aims) or t_s - self.t0_s > self.budget_s

    def report(self, t_s: float) -> str:
        """What was searched, for the abort reason."""
        p = self.plan
        skipped = f", {p.skipped} skipped next to obstacles" if p.skipped else ""
        why = "budget" if t_s - self.t0_s > self.budget_s else "all points"
        return (f"payload not seen: searched a {p.radius_m:.2f} m disc around ({p.centre[0]:.2f}, {p.centre[1]:.2f}) "
                f"m, looked at {len(self.looked)} of {len(p.aims)} points{skipped} in {t_s - self.t0_s:.0f} s "
                f"(ended by the {why}, budget {self.budget_s:g} s)")
