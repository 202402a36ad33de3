"""The reliability benchmark's analysis (gcs.campaign.reliability) and the exact binomial interval.

Nothing flies: the rows are synthetic `StoredRun` dicts shaped like `CampaignStore.runs()`'s.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import pytest

from gcs.campaign.reliability import (
    COLLISION,
    KILLED_BY_TIMEOUT,
    SAFE_REFUSALS,
    Outcome,
    bin_rates,
    bins_table,
    classify,
    equal_edges,
    failure_table,
    gust_of,
    levels_table,
    loss_of,
    markdown_table,
    offset_of,
    outcome_table,
    rate_table,
    tally,
)
from gcs.campaign.report import clopper_pearson_interval, wilson_interval
from gcs.planner.abort import ABORT_KINDS

# ------------------------------------------------------------------------------------ Clopper-Pearson


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (0, 10, 0.0, 0.3085),
    (10, 10, 0.6915, 1.0),
    (5, 10, 0.1871, 0.8129),
    (396, 400, 0.97460, 0.99727),
    (3, 1000, 0.000619, 0.008742),
    (200, 400, 0.4499, 0.5501),
])
def test_clopper_pearson_matches_known_values(k: int, n: int, lo: float, hi: float) -> None:
    got = clopper_pearson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-4 if lo > 0.01 else 1e-6)
    assert got[1] == pytest.approx(hi, abs=1e-4 if hi > 0.01 else 1e-6)


def test_clopper_pearson_edges_are_the_closed_forms() -> None:
    assert clopper_pearson_interval(0, 0) == (0.0, 1.0)
    for n in (1, 7, 400, 2000):
        lo, hi = clopper_pearson_interval(0, n)
        assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-9)
        lo, hi = clopper_pearson_interval(n, n)
        assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / n), rel=1e-9)
    lo, hi = clopper_pearson_interval(3, 10, alpha=0.10)  # a 90 % interval is narrower than the 95 %
    lo95, hi95 = clopper_pearson_interval(3, 10)
    assert lo95 < lo < hi < hi95
    with pytest.raises(ValueError):
        clopper_pearson_interval(11, 10)


def _exact_tail(k: int, n: int, p: float, upper: bool) -> Fraction:
    q = Fraction(p)
    terms = range(k, n + 1) if upper else range(0, k + 1)
    return sum((Fraction(math.comb(n, i)) * q ** i * (1 - q) ** (n - i) for i in terms), Fraction(0))


def test_clopper_pearson_bounds_solve_the_tail_equations_in_exact_arithmetic() -> None:
    k, n = 396, 400
    lo, hi = clopper_pearson_interval(k, n)
    assert float(_exact_tail(k, n, lo, upper=True)) == pytest.approx(0.025, rel=1e-9)
    assert float(_exact_tail(k, n, hi, upper=False)) == pytest.approx(0.025, rel=1e-9)


def test_clopper_pearson_is_wider_than_wilson() -> None:
    for k, n in ((1, 20), (10, 20), (380, 400), (396, 400)):
        (wl, wh), (cl, ch) = wilson_interval(k, n), clopper_pearson_interval(k, n)
        assert ch - cl > wh - wl and cl < k / n < ch


# ------------------------------------------------------------------------------------ classification


def row(seed: int, *, success: bool = False, kind: str | None = None, collisions: int | None = 0,
        summary: bool = True, exit_code: int | None = None, reason: str | None = None,
        params: dict[str, Any] | None = None) -> dict[str, Any]:
    """A `CampaignStore.runs()` row as the runner would have stored it."""
    s = {"success": success, "abort_kind": kind, "aborted_reason": None if success else (reason or "x"),
         "collisions": collisions, "delivered": success} if summary else None
    code = exit_code if exit_code is not None else (0 if success else 1)
    return {"seed": seed, "run_index": seed, "params": params or {}, "exit_code": code,
            "success": int(success and code == 0), "abort_kind": kind if summary else None,
            "aborted_reason": reason if not summary else (None if success else "x"), "summary": s,
            "wall_s": 30.0, "run_dir": f"/c/runs/seed_{seed}"}


def test_safe_refusals_are_the_stated_physical_reasons() -> None:
    assert SAFE_REFUSALS == {"payload_unreachable", "payload_too_heavy"}
    assert SAFE_REFUSALS <= set(ABORT_KINDS)


def test_classes() -> None:
    assert classify(row(1, success=True)).outcome is Outcome.DELIVERED
    assert classify(row(2, kind="payload_unreachable")).outcome is Outcome.REFUSED
    assert classify(row(3, kind="payload_too_heavy")).kind == "payload_too_heavy"
    failed = classify(row(4, kind="grasp_failed"))
    assert (failed.outcome, failed.kind, failed.success) == (Outcome.FAILED, "grasp_failed", False)
    assert classify(row(5)).kind == "not delivered"  # no abort_kind, not delivered


def test_a_collision_fails_even_when_the_summary_says_success() -> None:
    c = classify(row(1, success=True, collisions=2))
    assert (c.outcome, c.kind, c.success) == (Outcome.FAILED, COLLISION, False)
    assert classify(row(2, kind="payload_unreachable", collisions=1)).kind == COLLISION
    assert classify(row(3, success=True, collisions=None)).outcome is Outcome.FAILED  # not provably clean


def test_no_summary_tells_the_time_out_from_a_crash() -> None:
    killed = row(1, summary=False, exit_code=-9,
                 reason="no summary (exit code -9): ...\ncampaign: run exceeded 600 s and was killed")
    assert classify(killed) == classify({**row(1, summary=False, exit_code=-9, reason="no summary (exit code -9)"),
                                         "stderr_tail": "boom\ncampaign: run exceeded 600 s and was killed"})
    assert (classify(killed).outcome, classify(killed).kind) == (Outcome.NO_SUMMARY, KILLED_BY_TIMEOUT)
    crashed = classify(row(2, summary=False, exit_code=-11, reason="no summary (exit code -11): Segmentation"))
    assert (crashed.outcome, crashed.kind) == (Outcome.NO_SUMMARY, "crashed (exit -11)")


def _campaign() -> list[dict[str, Any]]:
    return [row(0, success=True), row(1, success=True), row(2, kind="payload_unreachable"),
            row(3, kind="grasp_failed"), row(4, kind="grasp_failed"), row(5, success=True, collisions=1),
            row(6, summary=False, exit_code=-9, reason="campaign: run exceeded 600 s")]


def test_tally_and_rates() -> None:
    t = tally(_campaign())
    assert t.n == 7 and t.successes == 3
    assert t.by_outcome == {Outcome.DELIVERED: 2, Outcome.REFUSED: 1, Outcome.FAILED: 3, Outcome.NO_SUMMARY: 1}
    assert t.seeds[(Outcome.FAILED, "grasp_failed")] == [3, 4]
    r = t.success_rate()
    assert (r.k, r.n) == (3, 7) and r.wilson == wilson_interval(3, 7)
    assert r.clopper_pearson == clopper_pearson_interval(3, 7)
    assert t.delivered_rate().k == 2


def test_tables_name_every_class_kind_and_the_refly_command() -> None:
    t = tally(_campaign())
    outcomes = markdown_table(outcome_table(t))
    for text in ("delivered clean", "safely refused", "payload_unreachable", "grasp_failed", COLLISION,
                 KILLED_BY_TIMEOUT):
        assert text in outcomes
    failures = failure_table(t)
    kinds = [r[1] for r in failures.rows]
    assert kinds[0] == "grasp_failed" and set(kinds) == {"grasp_failed", COLLISION, KILLED_BY_TIMEOUT}
    assert failures.rows[0][3] == "3, 4"
    assert failures.rows[0][4] == "aerograsp run /c/runs/seed_3/mission.yaml --seed 3"
    rates = rate_table(t)
    assert rates.rows[0][:3] == ["success", "3/7", "42.9 %"]
    assert "|---|---|---|---|---|" in markdown_table(rates)
    assert levels_table([("0", t), ("1", tally([]))], "gust").rows[1][-1] == "n/a"


# ------------------------------------------------------------------------------------ binning


def test_drawn_values() -> None:
    r = row(0, params={"sim.payload.position_m": [13.0, 4.0, 0.0], "sim.wind.gust_std_m_s": 0.4,
                       "sim.faults.uplink_loss": 0.01, "sim.faults.downlink_loss": 0.03})
    assert offset_of(r, [10.0, 0.0, 0.08]) == pytest.approx(5.0)
    assert gust_of(r) == 0.4 and loss_of(r) == 0.03
    assert gust_of(row(1)) is None and loss_of(row(1)) is None and offset_of(row(1), [0.0, 0.0]) is None


def test_bins_are_half_open_with_the_last_closed() -> None:
    assert equal_edges(0.0, 1.0, 4) == [0.0, 0.25, 0.5, 0.75, 1.0]
    with pytest.raises(ValueError):
        equal_edges(1.0, 1.0, 4)
    gusts = [(0.0, True), (0.1, False), (0.25, True), (0.6, True), (0.6, True), (1.0, False), (1.2, True)]
    runs = [row(i, success=ok, kind=None if ok else "timeout", params={"sim.wind.gust_std_m_s": g})
            for i, (g, ok) in enumerate(gusts)] + [row(99, success=True)]  # 1.2 outside, 99 without a value
    bins = bin_rates(runs, gust_of, equal_edges(0.0, 1.0, 4))
    assert [(b.rate.k, b.rate.n) for b in bins] == [(1, 2), (1, 1), (2, 2), (0, 1)]
    assert bins[1].rate.wilson == wilson_interval(1, 1)
    table = bins_table(bins, "gust strength", "m/s")
    assert [r[0] for r in table.rows] == ["[0.00, 0.25)", "[0.25, 0.50)", "[0.50, 0.75)", "[0.75, 1.00]"]
    assert table.rows[0][1:4] == ["2", "1", "50.0 %"]


def test_a_refusal_counts_as_a_success_in_its_bin() -> None:
    runs = [row(0, kind="payload_unreachable", params={"sim.wind.gust_std_m_s": 0.1}),
            row(1, kind="link_lost", params={"sim.wind.gust_std_m_s": 0.1})]
    (b,) = bin_rates(runs, gust_of, [0.0, 1.0])
    assert (b.rate.k, b.rate.n) == (1, 2)
    empty = bins_table(bin_rates([], gust_of, [0.0, 1.0]), "gust", "m/s")
    assert empty.rows[0][3:] == ["n/a", "n/a"]
