"""`DIR/report.md` and `DIR/report/*.png` from the campaign database (DESIGN.md contract).

The report states the success rate with its 95 % Wilson score interval (`clopper_pearson_interval`, the
exact interval, is beside it for `benchmarks/reliability.py`), the failures grouped by
`abort_kind` with the command that re-flies each one alone, and the summary metrics against each varied
parameter (a disk offset is plotted as its distance from the disk's centre).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.campaign.runner import refly_command
from gcs.campaign.spec import JsonValue
from gcs.campaign.store import StoredRun

__all__ = ["METRICS", "clopper_pearson_interval", "mass_error_kg", "parameter_axis", "wilson_interval", "write_report"]

Z_95 = 1.959963984540054  # two-sided 95 % standard normal quantile

# (label, how to read it from a stored run)
METRICS: tuple[tuple[str, str], ...] = (
    ("payload final error [m]", "payload_final_error_m"),
    ("min obstacle clearance [m]", "min_obstacle_clearance_m"),
    ("contact force mean [N]", "contact_force_mean_n"),
    ("contact force max [N]", "contact_force_max_n"),
    ("mass estimate error [kg]", "mass_error_kg"),
    ("mission time [s]", "mission_time_s"),
    ("wall time [s]", "wall_time_s"),
)


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927); (0, 1) when n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _binomial_log_pmfs(n: int) -> list[float]:
    """log C(n, i) for i = 0..n, through log-gamma (no overflow at n in the thousands)."""
    lg_n = math.lgamma(n + 1)
    return [lg_n - math.lgamma(i + 1) - math.lgamma(n - i + 1) for i in range(n + 1)]


def _binomial_sum(log_c: list[float], first: int, last: int, p: float) -> float:
    """P(first <= X <= last) for X ~ Binomial(n, p), 0 < p < 1: a sum of positive terms (no cancellation)."""
    n = len(log_c) - 1
    lp, lq = math.log(p), math.log1p(-p)
    return math.fsum(math.exp(log_c[i] + i * lp + (n - i) * lq) for i in range(first, last + 1))


def _bisect_increasing(f: Callable[[float], float]) -> float:
    """The root in (0, 1) of a function increasing in p (negative near 0, positive near 1)."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def clopper_pearson_interval(successes: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """Exact (Clopper-Pearson 1934) 1 - alpha interval for a binomial proportion; (0, 1) when n = 0.

    The lower bound is the p at which P(X >= k) = alpha/2, the upper the p at which P(X <= k) = alpha/2
    (X ~ Binomial(n, p)), each found by bisection on the binomial tail (log-gamma terms, so n = 400+ is
    safe); 0 when k = 0 and 1 when k = n. Never narrower than the nominal coverage asks.
    """
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        msg = f"successes must be in [0, n] (got {successes} of {n})"
        raise ValueError(msg)
    if not 0.0 < alpha < 1.0:
        msg = f"alpha must be in (0, 1) (got {alpha})"
        raise ValueError(msg)
    k, half = successes, alpha / 2.0
    log_c = _binomial_log_pmfs(n)
    lo = 0.0 if k == 0 else _bisect_increasing(lambda p: _binomial_sum(log_c, k, n, p) - half)
    hi = 1.0 if k == n else _bisect_increasing(lambda p: half - _binomial_sum(log_c, 0, k, p))
    return lo, hi


def mass_error_kg(run: StoredRun, true_mass_kg: float) -> float | None:
    """Estimated minus true payload mass (the true mass may itself be a varied parameter)."""
    est = (run["summary"] or {}).get("payload_mass_estimate_kg")
    if est is None:
        return None
    true = run["params"].get("sim.payload.mass_kg", true_mass_kg)
    return float(est) - float(true)


def _metric(run: StoredRun, key: str, true_mass_kg: float) -> float | None:
    if key == "mass_error_kg":
        return mass_error_kg(run, true_mass_kg)
    v = (run["summary"] or {}).get(key)
    return float(v) if isinstance(v, int | float) and math.isfinite(v) else None


def parameter_axis(value: JsonValue, centre: JsonValue) -> float | str:
    """The x-coordinate a parameter value is plotted at: a number, a disk offset's length, or a label."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, list) and isinstance(centre, list) and len(value) >= 2:
        return math.dist(_numbers(value[:2]), _numbers(centre[:2]))
    return str(value)


def _numbers(values: list[JsonValue]) -> list[float]:
    return [float(v) for v in values if isinstance(v, int | float)]


def _failure_group(run: StoredRun) -> str:
    if run["abort_kind"]:
        return str(run["abort_kind"])
    if run["summary"] is None:
        return f"no summary (exit {run['exit_code']})"
    # a summary without abort_kind (older `run`): group by the reason's first words instead
    prefix = (run["aborted_reason"] or "").split(":")[0].strip()[:40]
    return f"no abort_kind (exit {run['exit_code']}): {prefix}" if prefix else f"no abort_kind (exit {run['exit_code']})"


def _plot_success(runs: list[StoredRun], out: Path) -> None:
    import matplotlib.pyplot as plt

    n = len(runs)
    k = sum(r["success"] for r in runs)
    lo, hi = wilson_interval(k, n)
    groups: dict[str, int] = defaultdict(int)
    for r in runs:
        if not r["success"]:
            groups[_failure_group(r)] += 1
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6), gridspec_kw={"width_ratios": [1, 2]})
    p = k / n if n else 0.0
    a1.bar(["success"], [p], yerr=[[p - lo], [hi - p]], capsize=8, color="tab:green")
    a1.set_ylim(0, 1)
    a1.set_ylabel("rate")
    a1.set_title(f"{k}/{n} = {100 * p:.0f} % (95 % Wilson {100 * lo:.0f}-{100 * hi:.0f} %)", fontsize=9)
    names = sorted(groups, key=lambda g: -groups[g])
    a2.barh(names or ["(none)"], [groups[g] for g in names] or [0], color="tab:red")
    a2.set_xlabel("failed runs")
    a2.set_title("failures by abort_kind", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _plot_parameter(runs: list[StoredRun], name: str, centre: JsonValue, true_mass: float, out: Path) -> None:
    import matplotlib.pyplot as plt

    xs = [parameter_axis(r["params"].get(name), centre) for r in runs]
    labels = sorted({x for x in xs if isinstance(x, str)})
    xnum = [labels.index(x) if isinstance(x, str) else x for x in xs]
    cols = 4
    rows = math.ceil(len(METRICS) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.7 * rows), squeeze=False)
    for ax, (label, key) in zip(axes.flat, METRICS, strict=False):
        for ok, colour in ((True, "tab:green"), (False, "tab:red")):
            pts = [(x, _metric(r, key, true_mass)) for x, r in zip(xnum, runs, strict=True)
                   if bool(r["success"]) == ok]
            pts = [(x, y) for x, y in pts if y is not None]
            if pts:
                ax.scatter(*zip(*pts, strict=True), s=14, color=colour, label="success" if ok else "failed")
        if not ax.collections:
            ax.text(0.5, 0.5, "no run reported it", ha="center", va="center", transform=ax.transAxes, fontsize=8)
        ax.set_title(label, fontsize=8)
        if labels:
            ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(METRICS):]:
        ax.axis("off")
    is_offset = any(isinstance(r["params"].get(name), list) for r in runs)
    fig.suptitle(f"summary metrics vs {name}" + (" (|offset| from centre, m)" if is_offset else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _fmt(v: float | None, digits: int = 3) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def write_report(out_dir: Path, runs: list[StoredRun], meta: dict[str, Any], footer: str = "") -> Path:
    """Write DIR/report.md and DIR/report/*.png; returns the report path."""
    import matplotlib

    matplotlib.use("Agg")
    fig_dir = out_dir / "report"
    fig_dir.mkdir(parents=True, exist_ok=True)
    true_mass = float(meta.get("true_mass_kg", math.nan))
    n = len(runs)
    k = sum(int(r["success"]) for r in runs)
    lo, hi = wilson_interval(k, n)
    lines = [f"# Campaign report: {meta.get('mission_name', '?')}", "",
             f"Mission `{meta.get('mission_file', '?')}`, campaign seed {meta.get('seed')}, "
             f"{n} of {meta.get('runs', '?')} runs finished, engine {meta.get('engine', '?')}.", ""]
    specs = meta.get("specs", [])
    lines += ["Varied:", ""] + [f"- `{s}`" for s in specs] + [""] if specs else ["Nothing varied.", ""]
    lines += ["## Success rate", "",
              f"**{k}/{n} = {100 * k / n if n else 0:.1f} %** succeeded; 95 % Wilson interval "
              f"**{100 * lo:.1f} % - {100 * hi:.1f} %**.", "", "![success](report/success.png)", ""]
    _plot_success(runs, fig_dir / "success.png")
    lines += _failures_section(runs)
    lines += _metrics_section(runs, true_mass)
    varied = [s.partition("=")[0].strip() for s in specs]
    if varied and runs:
        lines += _parameters_section(runs, varied, meta.get("centres", {}), true_mass, fig_dir)
    lines += _runs_section(runs)
    if footer:
        lines += [footer, ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _failures_section(runs: list[StoredRun]) -> list[str]:
    """Failed runs grouped by abort_kind, each with the command that re-flies it alone."""
    failed = [r for r in runs if not r["success"]]
    lines = ["## Failures by abort_kind", ""]
    if not failed:
        lines += ["None.", ""]
    groups: dict[str, list[StoredRun]] = defaultdict(list)
    for r in failed:
        groups[_failure_group(r)].append(r)
    for name in sorted(groups, key=lambda g: -len(groups[g])):
        rs = groups[name]
        lines += [f"### {name}: {len(rs)} run(s), seeds {', '.join(str(r['seed']) for r in rs)}", "",
                  "| seed | exit | reason | re-fly |", "|---|---|---|---|"]
        for r in rs:
            reason = (r["aborted_reason"] or "").replace("|", "/").replace("\n", " ")[:160]
            lines.append(f"| {r['seed']} | {r['exit_code']} | {reason} | `{refly_command(r['run_dir'], r['seed'])}` |")
        lines.append("")
    return lines


def _metrics_section(runs: list[StoredRun], true_mass: float) -> list[str]:
    lines = ["## Summary metrics", "", "| metric | min | median | max | runs |", "|---|---|---|---|---|"]
    for label, key in METRICS:
        vals = sorted(v for v in (_metric(r, key, true_mass) for r in runs) if v is not None)
        if vals:
            lines.append(f"| {label} | {vals[0]:.3f} | {vals[len(vals) // 2]:.3f} | {vals[-1]:.3f} | {len(vals)} |")
        else:
            lines.append(f"| {label} | n/a | n/a | n/a | 0 |")
    lines.append("")
    return lines


def _parameters_section(runs: list[StoredRun], varied: list[str], centres: dict[str, JsonValue], true_mass: float,
                        fig_dir: Path) -> list[str]:
    """One plot of the metrics per varied parameter (a const spec says its value instead)."""
    lines = ["## Metrics against each varied parameter", ""]
    for i, name in enumerate(varied):
        values = {repr(r["params"].get(name)) for r in runs}
        if len(values) == 1:  # a const spec: nothing to plot against
            lines += [f"### `{name}`", "", f"The same in every run: {values.pop()}.", ""]
            continue
        png = f"param_{i}_{name.replace('.', '_').replace('[', '_').replace(']', '')}.png"
        _plot_parameter(runs, name, centres.get(name), true_mass, fig_dir / png)
        lines += [f"### `{name}`", "", f"![{name}](report/{png})", ""]
    return lines


def _runs_section(runs: list[StoredRun]) -> list[str]:
    lines = ["## Runs", "", "| seed | success | abort_kind | final error [m] | clearance [m] | F mean [N] | "
             "mission [s] | wall [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in runs:
        s = r["summary"] or {}
        lines.append(f"| {r['seed']} | {'yes' if r['success'] else 'no'} | {r['abort_kind'] or ''} | "
                     f"{_fmt(s.get('payload_final_error_m'))} | {_fmt(s.get('min_obstacle_clearance_m'))} | "
                     f"{_fmt(s.get('contact_force_mean_n'))} | {_fmt(s.get('mission_time_s'), 1)} | {r['wall_s']:.1f} |")
    lines.append("")
    return lines
