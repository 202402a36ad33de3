"""Campaign benchmark: how often does the parking-garage mission work under realistic uncertainty?

Run: .venv/bin/python benchmarks/campaign.py [--budget-min 30] [--workers 2] [--out DIR]
Flies the garage (missions/parking_garage.yaml) on the local engine with, per run (issue 15):
  payload truth within 0.5 m of the operator's estimate   sim.payload.position_m=disk:0.5@payload.position_m
  gusts of 2 m/s (standard deviation per axis)            sim.wind.gust_std_m_s=2.0
  load-cell bias +-0.5 N, noise 0.05 N                    sim.load_cell.bias_n=uniform:-0.5:0.5, noise_std_n=0.05
  5 % packet loss and 30 ms latency each way              sim.faults.{up,down}link_loss=0.05, *_latency_s=0.03
as many runs as fit in the budget: the first third with 1 worker, the rest with K workers (no new run
starts when the expected run time would overrun the budget). Prints the success rate with its 95 %
Wilson interval, failures by abort_kind, runs per core-hour and the K-worker vs 1-worker throughput
ratio (goal >= 0.85 K). Throughput is counted in simulated mission seconds per wall second, so runs
that abort early do not flatter either phase. The database and report land in --out.

Cheap flights (issue 27 item 5): .venv/bin/python benchmarks/campaign.py --compare [--runs 8] [--workers 2]
flies the plain garage (nothing varied: no gusts, bias or loss) at seeds 0..N-1 three ways and prints
each flight's wall time against the same flight alone (`compare`): alone, one at a time in
this warm process (what benchmarks/mission.py measures), then as a K-worker campaign on warm workers,
then with --fresh-process; goal: a warm campaign flight within 1.2x of the flight alone.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

from gcs.campaign.commands import plan_tasks
from gcs.campaign.engines import run_local
from gcs.campaign.report import wilson_interval, write_report
from gcs.campaign.runner import RunResult, RunTask
from gcs.campaign.sampling import run_seed
from gcs.campaign.spec import check_specs, parse_vary
from gcs.campaign.store import CampaignStore
from gcs.composition import sim_config

MISSION = Path(__file__).resolve().parents[1] / "missions" / "parking_garage.yaml"
VARY = [
    "sim.payload.position_m=disk:0.5@payload.position_m",
    "sim.wind.gust_std_m_s=2.0",
    "sim.load_cell.bias_n=uniform:-0.5:0.5",
    "sim.load_cell.noise_std_n=0.05",
    "sim.faults.uplink_loss=0.05",
    "sim.faults.downlink_loss=0.05",
    "sim.faults.uplink_latency_s=0.03",
    "sim.faults.downlink_latency_s=0.03",
]


class Phase:
    """One engine pass: flights with `workers` slots until `deadline` (monotonic seconds)."""

    def __init__(self, workers: int, deadline: float) -> None:
        self.workers = workers
        self.deadline = deadline
        self.results: list[RunResult] = []
        self.t0 = self.t1 = 0.0
        self.cpu_s = 0.0  # CPU time of this phase's flights (children of this process)
        self.load = (0.0, 0.0)  # 1-min load average at start and end (other users of the machine)

    def cpu_per_sim_s(self) -> float:
        sim = sum(float((r.summary or {}).get("mission_time_s") or 0.0) for r in self.results)
        return self.cpu_s / max(sim, 1e-9)

    def steady_rate(self) -> float:
        """Slots x mean per-flight real-time factor: the rate with no start-up or tail idle time."""
        rtf = [float((r.summary or {}).get("mission_time_s") or 0.0) / r.wall_s for r in self.results]
        return self.workers * sum(rtf) / max(len(rtf), 1)

    def sim_s_per_wall_s(self) -> float:
        sim = sum(float((r.summary or {}).get("mission_time_s") or 0.0) for r in self.results)
        return sim / max(self.t1 - self.t0, 1e-9)


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget-min", type=float, default=30.0, help="wall-clock budget [min]; default 30")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="K for the second phase")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="campaign directory (default: a new temporary one)")
    ap.add_argument("--compare", action="store_true",
                    help="instead: the garage alone vs warm workers vs fresh processes (cheap flights)")
    ap.add_argument("--runs", type=int, default=8, help="with --compare: flights per engine (seeds 0..N-1)")
    args = ap.parse_args()
    out: Path = args.out or Path(tempfile.mkdtemp(prefix="aerograsp-campaign-"))
    if args.compare:
        return compare(MISSION, args.runs, args.workers, args.seed, out)
    specs = [parse_vary(v) for v in VARY]
    data, effective = check_specs(MISSION, specs, sim_config)
    store = CampaignStore(out / "campaign.sqlite")
    meta = {"mission_file": str(MISSION), "mission_name": effective["name"], "specs": VARY, "seed": args.seed,
            "engine": "local", "true_mass_kg": effective["sim"]["payload"]["mass_kg"],
            "centres": {"sim.payload.position_m": effective["payload"]["position_m"]}}
    store.set_meta(meta)
    start = time.monotonic()
    budget_s = args.budget_min * 60.0
    index = [0]
    expected_run_s = [60.0]  # refined after the first run

    def tasks(phase: Phase) -> Iterator[RunTask]:
        # every phase flies at least one run per slot, so both rates exist even on a short budget
        started = 0
        while started < phase.workers or time.monotonic() + expected_run_s[0] <= phase.deadline:
            started += 1
            i = index[0]
            index[0] += 1
            (task,) = plan_tasks(data, effective, specs, run_seed(args.seed, i), 1, out, set(), False, 1800.0)
            yield RunTask(index=i, seed=task.seed, params=task.params, mission=task.mission, run_dir=task.run_dir,
                          header=task.header, timeout_s=task.timeout_s)

    phases = [Phase(1, start + budget_s / 3.0), Phase(args.workers, start + budget_s)]
    for phase in phases:
        def on_result(r: RunResult, phase: Phase = phase) -> None:
            store.add(r)
            phase.results.append(r)
            phase.t1 = time.monotonic()
            expected_run_s[0] = max(x.wall_s for x in phase.results)
            print(f"  seed {r.seed:4d} workers {phase.workers}: exit {r.exit_code} "
                  f"{'success' if r.success else (r.abort_kind or r.aborted_reason or '?')[:70]} "
                  f"({r.wall_s:.0f} s wall)", flush=True)

        cpu0 = _children_cpu_s()
        load0 = os.getloadavg()[0]
        phase.t0 = time.monotonic()
        run_local(tasks(phase), phase.workers, on_result)
        phase.cpu_s = _children_cpu_s() - cpu0
        phase.load = (load0, os.getloadavg()[0])
    elapsed_s = time.monotonic() - start
    runs = store.runs()
    n, k = len(runs), sum(int(r["success"]) for r in runs)
    lo, hi = wilson_interval(k, n)
    cores = min(args.workers, os.cpu_count() or 1)
    core_s = sum((p.t1 - p.t0) * min(p.workers, cores) for p in phases if p.results)
    print(f"\ngarage campaign: {n} runs in {elapsed_s / 60:.1f} min ({out})")
    print(f"success {k}/{n} = {100 * k / max(n, 1):.1f} %, 95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %")
    failures = Counter((r["abort_kind"] or (r["aborted_reason"] or "?").split(":")[0]) for r in runs if not r["success"])
    for kind, count in failures.most_common():
        print(f"  failed: {count:3d} x {kind}")
    print(f"runs per core-hour: {n / (core_s / 3600.0):.1f} (core-seconds {core_s:.0f})")
    one, many = phases
    if one.results and many.results:
        ratio = many.sim_s_per_wall_s() / one.sim_s_per_wall_s()
        print(f"throughput (simulated s per wall s): 1 worker {one.sim_s_per_wall_s():.2f} ({len(one.results)} runs), "
              f"{many.workers} workers {many.sim_s_per_wall_s():.2f} ({len(many.results)} runs): "
              f"ratio {ratio:.2f} (goal >= {0.85 * many.workers:.2f}); steady state (slots x per-flight "
              f"real-time factor) ratio {many.steady_rate() / one.steady_rate():.2f}")
        print(f"CPU per simulated second: 1 worker {one.cpu_per_sim_s():.3f} s, {many.workers} workers "
              f"{many.cpu_per_sim_s():.3f} s (equal = no cost of running flights side by side; a wall ratio "
              f"below K with equal CPU means the cores were busy with other work)")
        print(f"load average (1 min) at start/end: 1 worker {one.load[0]:.1f}/{one.load[1]:.1f}, "
              f"{many.workers} workers {many.load[0]:.1f}/{many.load[1]:.1f} on {os.cpu_count()} cores")
    report = write_report(out, runs, {**meta, "runs": n})
    print(f"report: {report}")
    store.close()


# ------------------------------------------------------------------ cheap flights: alone, warm, fresh

WALL_KEYS = {"wall_time_s", "mpc_solve_ms", "log_dir"}  # what differs between two flights of one seed


class Engine:
    """One way of flying the N seeds: its flights, campaign wall time, CPU and the load around it."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.wall_s: dict[int, float] = {}  # seed -> that flight's wall time
        self.summaries: dict[int, dict[str, object]] = {}
        self.elapsed_s = self.cpu_s = 0.0
        self.load = (0.0, 0.0)

    def add(self, seed: int, wall_s: float, summary: dict[str, object] | None) -> None:
        self.wall_s[seed] = wall_s
        self.summaries[seed] = {k: v for k, v in (summary or {}).items() if k not in WALL_KEYS}


def _self_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


def _alone(mission: Path, tasks: list[RunTask], out: Path) -> Engine:
    """Each flight alone, one at a time, in this process with its imports and MPC build warm (as
    benchmarks/mission.py flies it), through the same entry point as `aerograsp run`."""
    import contextlib
    import io
    import json

    import yaml

    from gcs.campaign.worker import fly_in_process
    from gcs.mission.schema import load_mission
    from gcs.mpc import TrajectoryMpc
    from gcs.planner.build import mpc_config

    eng = Engine("alone (one at a time, in-process)")
    TrajectoryMpc(mpc_config(load_mission(mission)))  # the OCP build a warm process has already done
    cpu0, load0, t0 = _self_cpu_s(), os.getloadavg()[0], time.monotonic()
    for task in tasks:
        run_dir = out / f"seed_{task.seed}"
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "mission.yaml").write_text(yaml.safe_dump(task.mission, sort_keys=False), encoding="utf-8")
        argv = ["run", str(run_dir / "mission.yaml"), "--seed", str(task.seed), "--summary",
                str(run_dir / "summary.json"), "--log-dir", str(run_dir / "log"), "--no-plots"]
        t = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            fly_in_process(argv, run_dir / "stderr.txt")
        eng.add(task.seed, time.perf_counter() - t, json.loads((run_dir / "summary.json").read_text()))
    eng.elapsed_s, eng.cpu_s = time.monotonic() - t0, _self_cpu_s() - cpu0
    eng.load = (load0, os.getloadavg()[0])
    return eng


def _campaign(name: str, tasks: list[RunTask], workers: int, fresh: bool) -> Engine:
    eng = Engine(name)
    cpu0, load0, t0 = _children_cpu_s(), os.getloadavg()[0], time.monotonic()
    run_local(tasks, workers, lambda r: eng.add(r.seed, r.wall_s, r.summary), fresh_process=fresh)
    eng.elapsed_s, eng.cpu_s = time.monotonic() - t0, _children_cpu_s() - cpu0  # workers are reaped by now
    eng.load = (load0, os.getloadavg()[0])
    return eng


def compare(mission: Path, runs: int, workers: int, seed: int, out: Path) -> None:
    """Print each engine's wall time per flight against the same flights alone (same seeds, same run)."""
    data, effective = check_specs(mission, [], sim_config)

    def tasks(name: str) -> list[RunTask]:
        return plan_tasks(data, effective, [], seed, runs, out / name, set(), False, None)

    alone = _alone(mission, tasks("alone"), out / "alone")
    engines = [alone, _campaign(f"warm workers ({workers})", tasks("warm"), workers, fresh=False),
               _campaign(f"fresh processes ({workers})", tasks("fresh"), workers, fresh=True)]
    mean_alone = sum(alone.wall_s.values()) / len(alone.wall_s)
    print(f"\n## Cheap flights: {mission.name}, seeds {seed}-{seed + runs - 1}, nothing varied ({out})\n")
    print("| engine | flights | wall s | flight wall s (mean) | flight / alone | campaign wall x slots / flights / "
          "alone | CPU s per flight | same summaries as alone | load 1 min start/end |")
    print("|---|---|---|---|---|---|---|---|---|")
    for eng in engines:
        slots = 1 if eng is alone else min(workers, os.cpu_count() or 1)
        per = [eng.wall_s[s] / alone.wall_s[s] for s in eng.wall_s]
        same = sum(eng.summaries[s] == alone.summaries.get(s) for s in eng.summaries)
        print(f"| {eng.name} | {len(eng.wall_s)} | {eng.elapsed_s:.0f} | {sum(eng.wall_s.values()) / len(per):.1f} | "
              f"{sum(per) / len(per):.3f} | {eng.elapsed_s * slots / len(per) / mean_alone:.3f} | "
              f"{eng.cpu_s / len(per):.1f} | {same}/{len(per)} | {eng.load[0]:.1f}/{eng.load[1]:.1f} |")
    _, warm, fresh = engines
    print(f"\nfresh processes / warm workers: flight wall {sum(fresh.wall_s.values()) / sum(warm.wall_s.values()):.3f}, "
          f"campaign wall {fresh.elapsed_s / warm.elapsed_s:.3f}, CPU {fresh.cpu_s / warm.cpu_s:.3f}")
    print(f"goal: a warm campaign flight <= 1.2 x the flight alone; {os.cpu_count()} cores, shared with other work "
          "(the load average says how much)")


if __name__ == "__main__":
    main()
