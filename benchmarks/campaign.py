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
    args = ap.parse_args()
    out: Path = args.out or Path(tempfile.mkdtemp(prefix="aerograsp-campaign-"))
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


if __name__ == "__main__":
    main()
