"""MPC solve-time benchmark: PANOC (alpaqa, compiled) vs IPOPT (CasADi) on the paper's scenarios.

Runs the closed loops of scenarios 1 and 3 (200 solves each) with both solvers in one process and
prints per-solve time percentiles, iterations, the IPOPT/PANOC ratio and the closed-loop agreement,
then the scaling with the horizon N in {13, 26, 52} and the obstacle slots N_o in {2, 8}.
Compare ratios within one run: this machine is shared and absolute times drift by tens of percent.

    .venv/bin/python benchmarks/mpc_bench.py            # full (the N = 52 builds take minutes once)
    .venv/bin/python benchmarks/mpc_bench.py --quick    # N in {13, 26} only
    .venv/bin/python benchmarks/mpc_bench.py --json out.json

Goal (issue 4), N = 26, N_o = 2: PANOC p50 <= 0.5 ms, p99 <= 2 ms, >= 15x faster than IPOPT at p50.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from gcs.mpc import MpcConfig, TrajectoryMpc
from scenarios.mpc import ScenarioRun, run_scenario


def stats(run: ScenarioRun) -> dict[str, Any]:
    ms = np.array([r.solve_time_s * 1e3 for r in run.results])
    its = np.array([r.iterations for r in run.results])
    s = run.summary()
    behaviour = (f"final err {100 * s['final_position_error_m']:.1f} cm" if run.spec.name == "3"
                 else f"min clearance {s['min_obstacle_clearance_m']:.3f} m")
    return {
        "p50": float(np.percentile(ms, 50)), "p90": float(np.percentile(ms, 90)),
        "p99": float(np.percentile(ms, 99)), "max": float(ms.max()),
        "it_p50": float(np.median(its)), "it_max": int(its.max()),
        "not_converged": int(sum(r.status != "converged" for r in run.results)), "n": len(ms),
        "behaviour": behaviour,
    }


def build(cfg: MpcConfig, solver: str) -> tuple[TrajectoryMpc, float]:
    t0 = time.perf_counter()
    mpc = TrajectoryMpc(cfg, solver=solver)
    return mpc, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip N = 52 (its PANOC builds are slow)")
    ap.add_argument("--no-scaling", action="store_true", help="only the N = 26, N_o = 2 table")
    ap.add_argument("--reps", type=int, default=1, help="closed-loop repetitions per cell (default 1)")
    ap.add_argument("--json", type=Path, help="also write all numbers to this file")
    args = ap.parse_args(argv)
    out: dict[str, Any] = {"main": {}, "scaling": []}

    print("## Solve time per MPC step, N = 26, N_o = 2 (closed loop, 200 solves per scenario)\n")
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores\n")
    base = MpcConfig(body_radius_m=0.0)
    mpcs = {"panoc": build(base, "panoc")[0], "ipopt": build(base, "ipopt")[0]}
    print("| scen | solver | p50 [ms] | p90 | p99 | max | iters p50 / max | not converged | p50 / panoc p50 |"
          " max traj. dev. from PANOC [m] | behaviour |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    goal_ok = True
    for scen in ("1", "3"):
        runs = {s: [run_scenario(scen, mpc=m) for _ in range(args.reps)] for s, m in mpcs.items()}
        merged = {s: _merge(r) for s, r in runs.items()}
        ref = runs["panoc"][0].states
        for s in mpcs:
            st = merged[s]
            dev = float(np.abs(runs[s][0].states[:, :3] - ref[:, :3]).max())
            ratio = st["p50"] / merged["panoc"]["p50"]
            st.update(ratio_to_panoc=ratio, dev_m=dev)
            print(f"| S{scen} | {s} | {st['p50']:.3f} | {st['p90']:.3f} | {st['p99']:.3f} | {st['max']:.3f} | "
                  f"{st['it_p50']:.0f} / {st['it_max']} | {st['not_converged']}/{st['n']} | {ratio:.2f} | "
                  f"{dev:.1e} | {st['behaviour']} |")
        out["main"][f"S{scen}"] = merged
        p, i = merged["panoc"], merged["ipopt"]
        goal_ok &= p["p50"] <= 0.5 and p["p99"] <= 2.0 and i["p50"] / p["p50"] >= 15.0
    print()
    for scen in ("1", "3"):
        p, i = out["main"][f"S{scen}"]["panoc"], out["main"][f"S{scen}"]["ipopt"]
        print(f"S{scen}: IPOPT/PANOC at p50 = {i['p50'] / p['p50']:.1f}x; PANOC p50 {p['p50']:.3f} ms "
              f"(goal <= 0.5), p99 {p['p99']:.3f} ms (goal <= 2)")
    print(f"goal met: {goal_ok}\n")

    if args.no_scaling:
        if args.json:
            args.json.write_text(json.dumps(out, indent=2) + "\n")
        return 0
    horizons = (13, 26) if args.quick else (13, 26, 52)
    print("## Scaling with horizon N and obstacle slots N_o\n")
    print("| solver | scen | N | N_o | p50 [ms] | p99 | max | iters p50 | p50 / p50(N=26,N_o=2) | build [s] | behaviour |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for solver in ("panoc", "ipopt"):
        rows = []
        for n_h in horizons:
            for n_o in (2, 8):
                mpc, build_s = build(MpcConfig(horizon=n_h, n_obstacles=n_o, body_radius_m=0.0), solver)
                for scen in ("1", "3"):
                    st = _merge([run_scenario(scen, mpc=mpc) for _ in range(args.reps)])
                    rows.append(dict(solver=solver, scen=scen, N=n_h, N_o=n_o, build_s=build_s, **st))
                build_s = 0.0
        for r in rows:
            ref = next(q for q in rows if q["scen"] == r["scen"] and q["N"] == 26 and q["N_o"] == 2)
            r["ratio"] = r["p50"] / ref["p50"]
            print(f"| {r['solver']} | S{r['scen']} | {r['N']} | {r['N_o']} | {r['p50']:.3f} | {r['p99']:.3f} | "
                  f"{r['max']:.3f} | {r['it_p50']:.0f} | {r['ratio']:.2f} | {r['build_s']:.1f} | {r['behaviour']} |")
        out["scaling"].extend(rows)
        sys.stdout.flush()
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


def _merge(runs: list[ScenarioRun]) -> dict[str, Any]:
    """Statistics over the solves of several repetitions of one closed loop."""
    if len(runs) == 1:
        return stats(runs[0])
    first = stats(runs[0])
    ms = np.concatenate([[r.solve_time_s * 1e3 for r in run.results] for run in runs])
    its = np.concatenate([[r.iterations for r in run.results] for run in runs])
    first.update(p50=float(np.percentile(ms, 50)), p90=float(np.percentile(ms, 90)),
                 p99=float(np.percentile(ms, 99)), max=float(ms.max()), it_p50=float(np.median(its)),
                 it_max=int(its.max()), n=len(ms),
                 not_converged=sum(int(sum(r.status != "converged" for r in run.results)) for run in runs))
    return first


if __name__ == "__main__":
    raise SystemExit(main())
