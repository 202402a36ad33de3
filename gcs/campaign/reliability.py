"""The analysis behind `benchmarks/reliability.py`: outcome classes, success rates with intervals, bins.

Plain functions on the campaign database's rows (`StoredRun`), so tests can feed them synthetic rows.
Each run falls in one class (`classify`):

- **delivered clean**: the summary says success and the simulator's truth counted no collision;
- **safely refused**: the GCS refused for a stated physical reason (`SAFE_REFUSALS`) and touched nothing;
- **failed**: everything else with a summary, by `abort_kind`; a run with collisions > 0 is the failure
  kind `collision` whatever its summary says;
- **no summary**: the flight left no summary: killed by the campaign's time-out (its stderr tail says
  ``campaign: run exceeded``) or crashed.

The success rate is (delivered clean + safely refused) / runs, stated with its 95 % Wilson and
Clopper-Pearson intervals; `bin_rates` splits it along one drawn quantity (gust strength, payload
offset, link loss).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from gcs.campaign.report import clopper_pearson_interval, wilson_interval
from gcs.campaign.runner import refly_command
from gcs.campaign.spec import JsonValue
from gcs.campaign.store import StoredRun
from gcs.planner.abort import AbortKind

__all__ = [
    "COLLISION",
    "KILLED_BY_TIMEOUT",
    "SAFE_REFUSALS",
    "TIMEOUT_MARK",
    "Bin",
    "Classified",
    "Outcome",
    "Rate",
    "Table",
    "Tally",
    "bin_rates",
    "bins_table",
    "classify",
    "equal_edges",
    "failure_table",
    "gust_of",
    "interval",
    "is_success",
    "loss_of",
    "levels_table",
    "markdown_table",
    "offset_of",
    "outcome_table",
    "pct",
    "rate",
    "rate_table",
    "tally",
]

# The aborts that count as a success: the GCS refused the payload for a stated physical reason before
# touching it (closer to an obstacle than the hull allows; weighed heavier than the vehicle can carry).
# Every other abort kind (grasp_failed, timeout, link_lost, target_lost, ...) is a failure.
SAFE_REFUSALS: frozenset[str] = frozenset({AbortKind.PAYLOAD_UNREACHABLE.value, AbortKind.PAYLOAD_TOO_HEAVY.value})
COLLISION = AbortKind.COLLISION.value  # the failure kind of a run whose simulator truth counted a collision
TIMEOUT_MARK = "campaign: run exceeded"  # what the runner appends to the stderr of a flight it killed
KILLED_BY_TIMEOUT = "killed by time-out"


class Outcome(StrEnum):
    DELIVERED = "delivered clean"
    REFUSED = "safely refused"
    FAILED = "failed"
    NO_SUMMARY = "no summary"


@dataclass(frozen=True)
class Classified:
    """One run's class and, within it, its kind (abort_kind, `collision`, time-out or crash)."""

    outcome: Outcome
    kind: str

    @property
    def success(self) -> bool:
        return self.outcome in (Outcome.DELIVERED, Outcome.REFUSED)


def classify(run: StoredRun) -> Classified:
    """The outcome class of one stored run (the module docstring's rules, in that order)."""
    summary = run.get("summary")
    if summary is None:
        tail = f"{run.get('stderr_tail') or ''}\n{run.get('aborted_reason') or ''}"
        if TIMEOUT_MARK in tail:
            return Classified(Outcome.NO_SUMMARY, KILLED_BY_TIMEOUT)
        return Classified(Outcome.NO_SUMMARY, f"crashed (exit {run.get('exit_code')})")
    collisions = summary.get("collisions")
    if isinstance(collisions, int | float) and collisions > 0:
        return Classified(Outcome.FAILED, COLLISION)
    kind = run.get("abort_kind") or summary.get("abort_kind")
    if run.get("success"):
        if collisions == 0:
            return Classified(Outcome.DELIVERED, "delivered")
        return Classified(Outcome.FAILED, "collisions unknown")  # no simulator truth: not provably clean
    if kind in SAFE_REFUSALS:
        return Classified(Outcome.REFUSED, str(kind))
    if kind:
        return Classified(Outcome.FAILED, str(kind))
    if summary.get("success"):  # the flight said success but exited non-zero
        return Classified(Outcome.FAILED, f"exit {run.get('exit_code')}")
    return Classified(Outcome.FAILED, "not delivered")


def is_success(run: StoredRun) -> bool:
    return classify(run).success


@dataclass(frozen=True)
class Rate:
    """k successes of n with both 95 % intervals."""

    k: int
    n: int
    wilson: tuple[float, float]
    clopper_pearson: tuple[float, float]

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else math.nan


def rate(k: int, n: int) -> Rate:
    return Rate(k, n, wilson_interval(k, n), clopper_pearson_interval(k, n))


@dataclass
class Tally:
    """Runs per class and per (class, kind), with the seeds of each kind."""

    n: int = 0
    by_outcome: dict[Outcome, int] = field(default_factory=lambda: dict.fromkeys(Outcome, 0))
    seeds: dict[tuple[Outcome, str], list[int]] = field(default_factory=lambda: defaultdict(list))
    run_dirs: dict[int, str] = field(default_factory=dict)

    @property
    def successes(self) -> int:
        return self.by_outcome[Outcome.DELIVERED] + self.by_outcome[Outcome.REFUSED]

    def success_rate(self) -> Rate:
        return rate(self.successes, self.n)

    def delivered_rate(self) -> Rate:
        return rate(self.by_outcome[Outcome.DELIVERED], self.n)


def tally(runs: Iterable[StoredRun]) -> Tally:
    t = Tally()
    for r in runs:
        c = classify(r)
        t.n += 1
        t.by_outcome[c.outcome] += 1
        t.seeds[(c.outcome, c.kind)].append(int(r["seed"]))
        t.run_dirs[int(r["seed"])] = str(r.get("run_dir", ""))
    return t


# ------------------------------------------------------------------------------------------ drawn values

def _number(v: JsonValue) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) else None


def gust_of(run: StoredRun) -> float | None:
    """The drawn gust standard deviation [m/s]."""
    return _number(run["params"].get("sim.wind.gust_std_m_s"))


def offset_of(run: StoredRun, centre: Sequence[float]) -> float | None:
    """Distance [m] in xy of the payload's drawn truth from the operator's estimate (``centre``)."""
    v = run["params"].get("sim.payload.position_m")
    if not (isinstance(v, list) and len(v) >= 2):
        return None
    xy = [_number(v[0]), _number(v[1])]
    if xy[0] is None or xy[1] is None:
        return None
    return math.dist((xy[0], xy[1]), (float(centre[0]), float(centre[1])))


def loss_of(run: StoredRun) -> float | None:
    """The worse of the drawn uplink and downlink loss fractions."""
    values = [_number(run["params"].get(f"sim.faults.{d}link_loss")) for d in ("up", "down")]
    present = [v for v in values if v is not None]
    return max(present) if present else None


@dataclass(frozen=True)
class Bin:
    lo: float
    hi: float
    rate: Rate


def equal_edges(lo: float, hi: float, bins: int) -> list[float]:
    """``bins`` equal-width bins over [lo, hi] (bins + 1 edges)."""
    if bins < 1 or not hi > lo:
        msg = f"need bins >= 1 and hi > lo (got {bins}, [{lo}, {hi}])"
        raise ValueError(msg)
    return [lo + (hi - lo) * i / bins for i in range(bins + 1)]


def bin_rates(runs: Iterable[StoredRun], value: Callable[[StoredRun], float | None],
              edges: Sequence[float]) -> list[Bin]:
    """The success rate per bin [edges[i], edges[i+1]) (the last bin closed); runs outside or without a value are left out."""
    k = [0] * (len(edges) - 1)
    n = [0] * (len(edges) - 1)
    for r in runs:
        v = value(r)
        if v is None or not edges[0] <= v <= edges[-1]:
            continue
        i = next((j for j in range(len(k)) if v < edges[j + 1]), len(k) - 1)
        n[i] += 1
        k[i] += int(is_success(r))
    return [Bin(edges[i], edges[i + 1], rate(k[i], n[i])) for i in range(len(k))]


# ------------------------------------------------------------------------------------------ tables

@dataclass
class Table:
    """A titled table of text cells: the benchmark prints it with rich and writes it as markdown."""

    title: str
    columns: list[str]
    rows: list[list[str]] = field(default_factory=list)
    note: str = ""


def markdown_table(t: Table) -> str:
    def cell(s: str) -> str:
        return s.replace("|", "\\|").replace("\n", " ")

    lines = [f"### {t.title}", "", "| " + " | ".join(t.columns) + " |", "|" + "---|" * len(t.columns)]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in t.rows]
    if t.note:
        lines += ["", t.note]
    return "\n".join(lines) + "\n"


def pct(p: float) -> str:
    return "n/a" if math.isnan(p) else f"{100 * p:.1f} %"


def interval(lo_hi: tuple[float, float]) -> str:
    return f"{100 * lo_hi[0]:.1f}-{100 * lo_hi[1]:.1f} %"


def outcome_table(t: Tally, title: str = "Outcomes") -> Table:
    """Runs per class, each class's kinds below it."""
    out = Table(title, ["class", "kind", "runs", "share"])
    for outcome in Outcome:
        count = t.by_outcome[outcome]
        out.rows.append([outcome.value, "", str(count), pct(count / t.n if t.n else math.nan)])
        kinds = sorted(((kind, s) for (o, kind), s in t.seeds.items() if o == outcome and o != Outcome.DELIVERED),
                       key=lambda ks: (-len(ks[1]), ks[0]))
        for kind, seeds in kinds:
            out.rows.append(["", kind, str(len(seeds)), pct(len(seeds) / t.n)])
    return out


def rate_table(t: Tally, title: str = "Success rate") -> Table:
    out = Table(title, ["rate", "k/n", "p", "Wilson 95 %", "Clopper-Pearson 95 %"],
                note="Success = delivered clean + safely refused (" + ", ".join(sorted(SAFE_REFUSALS)) + ").")
    for name, r in (("success", t.success_rate()), ("delivered clean only", t.delivered_rate())):
        out.rows.append([name, f"{r.k}/{r.n}", pct(r.p), interval(r.wilson), interval(r.clopper_pearson)])
    return out


def failure_table(t: Tally, title: str = "Failures by kind", max_seeds: int = 40) -> Table:
    """Every failed or summary-less kind with its seeds and the command that re-flies the first one."""
    out = Table(title, ["class", "kind", "runs", "seeds", "re-fly the first"])
    bad = [(o, kind, s) for (o, kind), s in t.seeds.items() if o in (Outcome.FAILED, Outcome.NO_SUMMARY)]
    for o, kind, seeds in sorted(bad, key=lambda x: (-len(x[2]), x[1])):
        shown = ", ".join(str(s) for s in seeds[:max_seeds]) + (f", ... (+{len(seeds) - max_seeds})"
                                                                 if len(seeds) > max_seeds else "")
        out.rows.append([o.value, kind, str(len(seeds)), shown, refly_command(t.run_dirs[seeds[0]], seeds[0])])
    if not bad:
        out.note = "None."
    return out


def bins_table(bins: list[Bin], quantity: str, unit: str, digits: int = 2) -> Table:
    out = Table(f"Success rate against {quantity}", [f"{quantity} [{unit}]", "n", "successes", "rate", "Wilson 95 %"])
    for b in bins:
        closing = "]" if b is bins[-1] else ")"
        out.rows.append([f"[{b.lo:.{digits}f}, {b.hi:.{digits}f}{closing}", str(b.rate.n), str(b.rate.k),
                         pct(b.rate.p), interval(b.rate.wilson) if b.rate.n else "n/a"])
    return out


def levels_table(levels: Sequence[tuple[str, Tally]], quantity: str) -> Table:
    """One row per fixed level of ``quantity`` (the gust sweep): the classes, the rate and both intervals."""
    out = Table(f"Success rate against {quantity}", [quantity, "n", "delivered clean", "safely refused", "failed",
                                                     "no summary", "rate", "Wilson 95 %", "Clopper-Pearson 95 %"])
    for label, t in levels:
        r = t.success_rate()
        out.rows.append([label, str(t.n), *(str(t.by_outcome[o]) for o in Outcome), pct(r.p),
                         interval(r.wilson) if t.n else "n/a", interval(r.clopper_pearson) if t.n else "n/a"])
    return out
