"""Issue 25: the search pattern (sans-IO) over the disc the stated uncertainty and the estimate's error
leave open: coverage, obstacles respected, the walk and its budget, and what the abort says."""

from __future__ import annotations

import math

import pytest

from gcs.planner.search import Search, plan_search


def _open(_: tuple[float, float]) -> float:
    return math.inf


def test_that_the_rings_cover_the_disc_within_one_spacing() -> None:
    plan = plan_search((5.0, 1.0), 1.5, (-2.0, 0.0), 0.5, _open, 0.25)
    assert plan.aims[0] == (5.0, 1.0) and plan.skipped == 0
    assert all(math.dist(a, (5.0, 1.0)) <= 1.5 + 1e-9 for a in plan.aims)
    for k in range(200):  # every point of the disc is within one spacing of an aim point
        r, th = 1.5 * math.sqrt((k % 20) / 19), 2.0 * math.pi * k / 200
        p = (5.0 + r * math.cos(th), 1.0 + r * math.sin(th))
        assert min(math.dist(p, a) for a in plan.aims) <= 0.5
    assert all(s == (a[0] - 2.0, a[1]) for a, s in zip(plan.aims, plan.standoffs, strict=True))


def test_that_stand_offs_next_to_obstacles_are_skipped() -> None:
    def wall(p: tuple[float, float]) -> float:  # a wall along y = 1.5
        return 1.5 - p[1]
    plan = plan_search((0.0, 0.0), 1.5, (0.0, 0.5), 0.5, wall, 0.25)
    assert plan.skipped > 0 and all(1.5 - s[1] >= 0.25 for s in plan.standoffs)
    with pytest.raises(ValueError, match="spacing"):
        plan_search((0.0, 0.0), 1.0, (0.0, 0.0), 0.0, _open, 0.25)


def test_that_the_walk_dwells_at_each_point_and_ends_on_the_budget_with_a_report() -> None:
    plan = plan_search((0.0, 0.0), 1.0, (-2.0, 0.0), 0.5, _open, 0.25)
    search = Search(plan, t0_s=10.0, budget_s=12.0, dwell_s=1.0)
    t, pos = 10.0, plan.standoffs[0]
    while (step := search.step(t, pos, 0.0)) is not None:
        pos = step[0]  # the vehicle is where it was sent (the next tick it has arrived)
        t += 0.1
    # 1 s of dwell per point (+ a tick to arrive): ~11 of the points in the 12 s budget
    assert 9 <= len(search.looked) <= 12 < len(plan.aims)
    assert search.looked == list(plan.aims[: len(search.looked)])
    text = search.report(t)
    assert text.startswith("payload not seen: searched a 1.00 m disc around (0.00, 0.00) m, looked at ")
    assert text.endswith("(ended by the budget, budget 12 s)")


def test_that_a_vehicle_far_from_the_stand_off_is_not_counted_as_looking() -> None:
    plan = plan_search((0.0, 0.0), 0.5, (-2.0, 0.0), 0.5, _open, 0.25)
    search = Search(plan, t0_s=0.0, budget_s=60.0, dwell_s=1.0)
    for k in range(30):
        assert search.step(0.1 * k, (5.0, 5.0), 0.0) == (plan.standoffs[0], plan.aims[0])
    assert search.looked == []
