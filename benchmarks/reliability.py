"""Reliability benchmark (issue 27 item 6): how often does the garage work on an ordinary real day?

    .venv/bin/python benchmarks/reliability.py [--runs 400] [--workers 2] [--seed 27000] [--out DIR] [--resume]
    .venv/bin/python benchmarks/reliability.py --gust-sweep [--runs-per-level 80] [...]

Flies missions/parking_garage.yaml (`sim.realism.preset` px4 unless --preset) with the campaign
machinery (`plan_tasks`, `run_local`, `CampaignStore`, `write_report`), every run drawing (`DRAWS`):
the payload's truth within 0.5 m of the operator's estimate, its mass 0.1-0.3 kg, a steady wind of up
to 0.7 m/s per horizontal axis, gusts 0-1 m/s, a load cell biased +-0.5 N with 0.02-0.08 N noise, up to
5 % loss and 50 ms latency each way, up to 30 % camera frames dropped. Run i flies seed S + i.

It prints (and writes to DIR/reliability.md) the outcome classes (delivered clean, safely refused,
failed by kind, no summary: killed by the time-out or crashed; `gcs.campaign.reliability`), the success
rate (delivered clean + safely refused) / runs with its 95 % Wilson and Clopper-Pearson intervals,
the failures by kind with their seeds and the command that re-flies one, the rate against gust
strength, payload offset and link loss (4 bins each), and the wall time (total, per flight, runs per
core-hour). DIR also gets the campaign's own report.md and figures.

`--gust-sweep` flies the same draws with the gust fixed at 0, 0.5, 1, 1.5 and 2 m/s, N runs each
(the same seeds at every level, so the levels differ in the gust alone), one campaign per level in
DIR/gust_<g>/, interleaved so a partial sweep stays balanced; it reports the rate per level.

`--resume` continues a campaign in DIR (it refuses a different mission file, draw list or seed;
--runs may grow): only the seeds not yet in the database fly. Ctrl-C keeps every finished run.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import signal
import statistics
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

from rich.console import Console
from rich.markup import escape
from rich.table import Table as RichTable

from gcs.campaign.commands import plan_tasks
from gcs.campaign.engines import run_local
from gcs.campaign.reliability import (
    Table,
    Tally,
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
from gcs.campaign.report import write_report
from gcs.campaign.runner import RunResult, RunTask
from gcs.campaign.spec import VarySpec, check_specs, get_path, parse_vary
from gcs.campaign.store import CampaignStore, StoredRun
from gcs.composition import sim_config

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "parking_garage.yaml"
GUST = "sim.wind.gust_std_m_s"
DRAWS = [
    "sim.payload.position_m=disk:0.5@payload.position_m",
    "sim.payload.mass_kg=uniform:0.1:0.3",
    "sim.wind.steady_m_s[0]=uniform:-0.7:0.7",
    "sim.wind.steady_m_s[1]=uniform:-0.7:0.7",
    f"{GUST}=uniform:0:1",
    "sim.load_cell.bias_n=uniform:-0.5:0.5",
    "sim.load_cell.noise_std_n=uniform:0.02:0.08",
    "sim.faults.uplink_loss=uniform:0:0.05",
    "sim.faults.downlink_loss=uniform:0:0.05",
    "sim.faults.uplink_latency_s=uniform:0:0.05",
    "sim.faults.downlink_latency_s=uniform:0:0.05",
    "sim.faults.camera_dropout=uniform:0:0.3",
]
GUST_LEVELS = (0.0, 0.5, 1.0, 1.5, 2.0)
BINS = 4


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def refuse(why: str) -> NoReturn:
    """Bad input (another campaign in --out): exit 2, as `aerograsp campaign` does."""
    print(f"reliability: {why}", file=sys.stderr)
    raise SystemExit(2)


def draws(preset: str, gust: float | None = None) -> list[str]:
    """The per-run draws (the gust fixed at ``gust`` when given) plus the realism preset."""
    out = [f"{GUST}={gust:g}" if gust is not None and d.startswith(f"{GUST}=") else d for d in DRAWS]
    return [*out, f"sim.realism.preset={preset}"]


def spec_range(specs: list[VarySpec], name: str) -> tuple[float, float] | None:
    """What a uniform draws from, or [0, R] for a disk (the bins' range); None for a constant."""
    for s in specs:
        if s.name == name and s.dist.kind == "uniform":
            lo, hi = s.dist.numbers()
            return (lo, hi) if hi > lo else None
        if s.name == name and s.dist.kind == "disk":
            return 0.0, s.dist.numbers()[0]
    return None


@dataclass
class Campaign:
    """One campaign directory: its store, its identity and the runs it still has to fly."""

    label: str
    out: Path
    store: CampaignStore
    meta: dict[str, Any]
    tasks: list[RunTask]
    centre: list[float]


def open_campaign(label: str, out: Path, specs_text: list[str], args: argparse.Namespace, runs: int) -> Campaign:
    specs = [parse_vary(t) for t in specs_text]
    data, effective = check_specs(MISSION, specs, sim_config)
    planned = plan_tasks(data, effective, specs, args.seed, runs, out, set(), False, args.run_timeout,
                         sim_config, str(MISSION))
    centre = get_path(effective, ("payload", "position_m"))
    assert isinstance(centre, list)
    meta = {"mission_file": str(MISSION), "mission_sha256": hashlib.sha256(MISSION.read_bytes()).hexdigest(),
            "mission_name": effective["name"], "specs": specs_text, "seed": args.seed, "engine": "local",
            "centres": {"sim.payload.position_m": centre}, "true_mass_kg": effective["sim"]["payload"]["mass_kg"]}
    store = CampaignStore(out / "campaign.sqlite")
    old, finished = store.meta(), store.finished_seeds()
    if finished and not args.resume:
        refuse(f"{out} already holds {len(finished)} finished run(s); give --resume or another --out")
    for key in ("mission_sha256", "specs", "seed"):
        if key in old and old[key] != meta[key]:
            refuse(f"cannot --resume {out}: its {key} differs ({old[key]!r} vs {meta[key]!r})")
    meta.update({k: v for k, v in old.items() if k.startswith("session_")})
    meta["runs"] = max(runs, int(old.get("runs", 0)))
    store.set_meta(meta)
    return Campaign(label, out, store, meta, [t for t in planned if t.seed not in finished],
                    [float(c) for c in centre if isinstance(c, int | float)])


def fly(campaigns: list[Campaign], workers: int) -> bool:
    """Fly every campaign's tasks interleaved on one pool; True when interrupted. Each finished run is
    one row of its campaign's store, and the session's wall and core seconds are added to its meta."""
    by_dir = {t.run_dir: c for c in campaigns for t in c.tasks}
    total = sum(len(c.tasks) for c in campaigns)
    slots = min(workers, os.cpu_count() or 1)
    base = {id(c): (float(c.meta.get("session_wall_s", 0.0)), float(c.meta.get("session_core_s", 0.0)),
                    int(c.meta.get("session_flown", 0))) for c in campaigns}
    flown = dict.fromkeys(base, 0)
    t0 = time.monotonic()
    done = [0]

    def queue() -> Iterator[RunTask]:
        for i in range(max((len(c.tasks) for c in campaigns), default=0)):
            yield from (c.tasks[i] for c in campaigns if i < len(c.tasks))

    def on_result(r: RunResult) -> None:
        c = by_dir[r.run_dir]
        c.store.add(r)
        done[0] += 1
        flown[id(c)] += 1
        elapsed = time.monotonic() - t0
        for x in campaigns:  # the session's time belongs to every campaign flown side by side
            w, cs, f = base[id(x)]
            x.meta.update(session_wall_s=w + elapsed, session_core_s=cs + elapsed * slots,
                          session_flown=f + flown[id(x)])
            x.store.set_meta({k: v for k, v in x.meta.items() if k.startswith("session_")})
        cls = classify({**_row(r), "stderr_tail": r.stderr_tail})
        print(f"  [{done[0]:4d}/{total}] {c.label}seed {r.seed}: {cls.outcome.value}"
              f"{'' if cls.kind == 'delivered' else ' / ' + cls.kind} ({r.wall_s:.0f} s)", flush=True)

    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        run_local(queue(), workers, on_result)
    except KeyboardInterrupt:
        return True
    finally:
        signal.signal(signal.SIGTERM, previous)
    return False


def _row(r: RunResult) -> StoredRun:
    return {"seed": r.seed, "params": r.params, "exit_code": r.exit_code, "success": int(r.success),
            "abort_kind": r.abort_kind, "aborted_reason": r.aborted_reason, "summary": r.summary,
            "run_dir": r.run_dir, "wall_s": r.wall_s}


def stored_runs(c: Campaign) -> list[StoredRun]:
    """The store's rows, each with the stderr tail its run left (to tell a time-out from a crash)."""
    runs = c.store.runs()
    for r in runs:
        try:
            r["stderr_tail"] = (Path(r["run_dir"]) / "stderr.txt").read_text(encoding="utf-8")[-2000:]
        except OSError:
            r["stderr_tail"] = ""
    return runs


def session_totals(campaigns: list[Campaign]) -> tuple[float, float, int]:
    """(wall s, core s, flights) of the sessions that flew these campaigns (flown side by side)."""
    metas = [c.store.meta() for c in campaigns]
    return (max(float(m.get("session_wall_s", 0.0)) for m in metas),
            max(float(m.get("session_core_s", 0.0)) for m in metas),
            sum(int(m.get("session_flown", 0)) for m in metas))


def wall_table(runs: list[StoredRun], campaigns: list[Campaign]) -> Table:
    wall = [float(r["wall_s"]) for r in runs]
    total_s, core_s, flown = session_totals(campaigns)
    t = Table("Wall time", ["quantity", "value"],
              note="Total and core time are summed over the sessions that flew these runs (--resume adds up); "
                   "a core-hour is one core's hour: min(workers, cores) slots.")
    t.rows += [["runs in the database", str(len(runs))], ["total wall time", f"{total_s / 60:.1f} min"],
               ["wall per flight (total / flights flown)", f"{total_s / flown:.1f} s" if flown else "n/a"]]
    if wall:
        t.rows.append(["one flight's own wall time: median / max", f"{statistics.median(wall):.1f} / {max(wall):.1f} s"])
    t.rows.append(["runs per core-hour", f"{flown / (core_s / 3600.0):.1f}" if core_s > 0 else "n/a"])
    return t


def analysis_tables(runs: list[StoredRun], specs_text: list[str], c: Campaign) -> list[Table]:
    specs = [parse_vary(s) for s in specs_text]
    t = tally(runs)
    tables = [outcome_table(t), rate_table(t), failure_table(t)]
    axes = ((GUST, "gust strength", "m/s", gust_of),
            ("sim.payload.position_m", "payload offset", "m", lambda r: offset_of(r, c.centre)),
            ("sim.faults.uplink_loss", "link loss (max of up, down)", "fraction", loss_of))
    for name, quantity, unit, value in axes:
        span = spec_range(specs, name)
        if span is not None:
            tables.append(bins_table(bin_rates(runs, value, equal_edges(*span, BINS)), quantity, unit,
                                     digits=3 if unit == "fraction" else 2))
    tables.append(wall_table(runs, [c]))
    return tables


def show(console: Console, tables: list[Table]) -> None:
    for t in tables:
        rt = RichTable(title=t.title, title_justify="left")
        for col in t.columns:
            rt.add_column(escape(col), overflow="fold")
        for row in t.rows:
            rt.add_row(*(escape(c) for c in row))
        console.print(rt)
        if t.note:
            console.print(escape(t.note))


def header(title: str, args: argparse.Namespace, specs_text: list[str], runs: int) -> str:
    lines = [f"# {title}", "", f"`benchmarks/reliability.py`, {time.strftime('%Y-%m-%d %H:%M')}, host "
             f"{os.uname().nodename} ({os.cpu_count()} cores, {args.workers} workers), mission "
             f"`{MISSION.relative_to(ROOT)}`, campaign seed {args.seed} (run i flies seed {args.seed} + i), "
             f"{runs} runs requested.", "", "Drawn per run:", ""]
    return "\n".join(lines + [f"- `{s}`" for s in specs_text]) + "\n"


def finish(md_path: Path, title: str, tables: list[Table], preamble: str, console: Console) -> None:
    show(console, tables)
    md_path.write_text(preamble + "\n" + "\n".join(markdown_table(t) for t in tables), encoding="utf-8")
    console.print(f"written: {md_path}")


def main_single(args: argparse.Namespace, console: Console) -> bool:
    out: Path = args.out or Path("runs/reliability")
    specs_text = draws(args.preset)
    c = open_campaign("", out, specs_text, args, args.runs)
    console.print(f"reliability: {out}: {len(c.tasks)} run(s) to fly of {c.meta['runs']}, {args.workers} worker(s)")
    interrupted = fly([c], args.workers)
    runs = stored_runs(c)
    write_report(out, runs, c.meta)
    title = f"Reliability: the garage on an ordinary real day ({args.preset})"
    finish(out / "reliability.md", title, analysis_tables(runs, specs_text, c),
           header(title, args, specs_text, c.meta["runs"]), console)
    c.store.close()
    return interrupted


def main_sweep(args: argparse.Namespace, console: Console) -> bool:
    out: Path = args.out or Path("runs/reliability-gust")
    camps = [open_campaign(f"gust {g:g} ", out / f"gust_{g:g}", draws(args.preset, g), args, args.runs_per_level)
             for g in GUST_LEVELS]
    console.print(f"reliability gust sweep: {out}: {sum(len(c.tasks) for c in camps)} run(s) to fly, "
                  f"{args.workers} worker(s)")
    interrupted = fly(camps, args.workers)
    levels: list[tuple[str, Tally]] = []
    failures = Table("Failures by gust level and kind", ["gust [m/s]", *failure_table(Tally()).columns])
    all_runs: list[StoredRun] = []
    for g, c in zip(GUST_LEVELS, camps, strict=True):
        runs = stored_runs(c)
        write_report(c.out, runs, c.meta)
        levels.append((f"{g:g}", tally(runs)))
        all_runs += runs
        failures.rows += [[f"{g:g}", *r] for r in failure_table(levels[-1][1]).rows]
    failures.note = "" if failures.rows else "None."
    table = levels_table(levels, "gust std [m/s]")
    table.note = (f"{args.runs_per_level} run(s) per level, the same seeds at every level: the draws differ in the "
                  "gust alone.")
    title = f"Reliability against gust strength ({args.preset})"
    listed = [f"{GUST}={'|'.join(f'{g:g}' for g in GUST_LEVELS)} (one level per campaign)"
              if d.startswith(f"{GUST}=") else d for d in draws(args.preset)]
    text = header(title, args, listed, args.runs_per_level * len(GUST_LEVELS))
    finish(out / "reliability_gust.md", title, [table, failures, wall_table(all_runs, camps)],
           text, console)
    for c in camps:
        c.store.close()
    return interrupted


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--runs", type=int, default=400, help="flights (default 400)")
    ap.add_argument("--workers", type=int, default=2, help="flights at once (default 2)")
    ap.add_argument("--seed", type=int, default=27000, help="campaign seed: run i flies seed S+i (default 27000)")
    ap.add_argument("--out", type=Path, help="campaign directory (default runs/reliability, runs/reliability-gust)")
    ap.add_argument("--resume", action="store_true", help="continue the campaign in --out (finished seeds are kept)")
    ap.add_argument("--preset", choices=["px4", "px4_gps", "ideal"], default="px4",
                    help="sim.realism.preset (default px4)")
    ap.add_argument("--run-timeout", type=float, default=None,
                    help="kill a flight after S wall seconds (default: its mission's time budget at real time, "
                         "as `aerograsp campaign`; a garage flight takes ~30-45 s)")
    ap.add_argument("--gust-sweep", action="store_true", help="fly the gust sweep instead (gust fixed per level)")
    ap.add_argument("--runs-per-level", type=int, default=80, help="--gust-sweep: flights per gust level (default 80)")
    args = ap.parse_args(argv)
    for name in ("runs", "workers", "runs_per_level"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    console = Console(width=160)
    interrupted = main_sweep(args, console) if args.gust_sweep else main_single(args, console)
    if interrupted:
        console.print("interrupted: finished runs are kept; continue with --resume")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
