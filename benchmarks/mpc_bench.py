"""MPC solve-time benchmark: PANOC (alpaqa, compiled) against the strongest classical baselines.

Runs the closed loops of scenarios 1-3 (200 solves each, the scenarios' own configuration) with every
solver in one process, interleaved (rep by rep, scenario by scenario), and prints per-solve wall and
thread-CPU time percentiles, iterations, the closed-loop agreement with PANOC, and PANOC's p50 / p99
against the fastest baseline of the same run. Baselines: IPOPT on the single-shooting problem (the
old reference), IPOPT and fatrop on the multiple-shooting twin (``ocp_ms``), with and without gcc -O3
JIT, and PANOC with the old L-BFGS memory 10. Then the scaling with the horizon N in {13, 26, 52} and
the obstacle slots N_o in {2, 8}.
On this shared 2-core machine the wall-clock tail is mostly preemption by other processes: the CPU
columns are the solver's own tail; compare ratios within one run.

    .venv/bin/python benchmarks/mpc_bench.py --no-scaling      # the goal table (JIT builds ~1-3 min)
    .venv/bin/python benchmarks/mpc_bench.py --no-jit --quick  # no JIT rows, N in {13, 26}
    .venv/bin/python benchmarks/mpc_bench.py --json out.json

Goals (issue 16), N = 26, N_o = 2: PANOC p99 <= 1 ms and max <= 2 ms in S1-S3; PANOC >= 3x faster
than the fastest baseline at p50 and >= 2x at p99; closed loops identical to 1e-4 m.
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
from scenarios.mpc import ScenarioRun, run_scenario, scenario_config

BASELINES = ("ipopt", "ipopt_ms", "fatrop_ms")
JIT_BASELINES = ("ipopt_ms_jit", "fatrop_ms_jit")
SCENS = ("1", "2", "3")


def _pct(a: np.ndarray) -> dict[str, float]:
    return {"p50": float(np.percentile(a, 50)), "p90": float(np.percentile(a, 90)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def stats(runs: list[ScenarioRun]) -> dict[str, Any]:
    """Statistics over the solves of one or more repetitions of one closed loop."""
    run = runs[0]
    ms = np.concatenate([[r.solve_time_s * 1e3 for r in q.results] for q in runs])
    cpu = np.concatenate([[r.solve_cpu_s * 1e3 for r in q.results] for q in runs])
    its = np.concatenate([[r.iterations for r in q.results] for q in runs])
    s = run.summary()
    if run.spec.name == "3":
        behaviour = f"final err {100 * s['final_position_error_m']:.1f} cm"
    else:
        behaviour = f"min clearance {s['min_obstacle_clearance_m']:.3f} m, in FoV {100 * s['target_in_fov_fraction']:.0f} %"
    return {
        **_pct(ms), "cpu": _pct(cpu), "it_p50": float(np.median(its)), "it_p99": float(np.percentile(its, 99)),
        "it_max": int(its.max()), "n": len(ms),
        "not_converged": sum(int(sum(r.status != "converged" for r in q.results)) for q in runs),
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
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT baselines (each gcc -O3 build takes minutes)")
    ap.add_argument("--reps", type=int, default=2, help="closed-loop repetitions per cell (default 2)")
    ap.add_argument("--json", type=Path, help="also write all numbers to this file")
    args = ap.parse_args(argv)
    out: dict[str, Any] = {"main": {}, "scaling": []}

    print("## Solve time per MPC step, N = 26, N_o = 2 (closed loop, 200 solves per scenario and rep)\n")
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores\n")
    base = scenario_config()
    old = base.model_copy(update={"solver": base.solver.model_copy(update={"panoc_lbfgs_memory": 10})})
    names = ("panoc", "panoc_mem10", *BASELINES, *(() if args.no_jit else JIT_BASELINES))
    mpcs: dict[str, TrajectoryMpc] = {}
    for name in names:
        mpc, build_s = build(old if name == "panoc_mem10" else base, "panoc" if name == "panoc_mem10" else name)
        mpcs[name] = mpc
        print(f"built {name} in {build_s:.1f} s", file=sys.stderr, flush=True)
    runs: dict[tuple[str, str], list[ScenarioRun]] = {(s, n): [] for s in SCENS for n in names}
    for _ in range(args.reps):  # interleaved: drift of the shared machine hits every solver alike
        for scen in SCENS:
            for name in names:
                runs[(scen, name)].append(run_scenario(scen, mpc=mpcs[name]))
    print("| scen | solver | wall p50 [ms] | p99 | max | CPU p50 [ms] | p99 | max | iters p50 / p99 / max |"
          " not conv. | max dev. from PANOC [m] | behaviour |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    goal_rows = []
    for scen in SCENS:
        ref = runs[(scen, "panoc")][0].states
        cell = {}
        for name in names:
            st = stats(runs[(scen, name)])
            st["dev_m"] = max(float(np.abs(r.states[:, :3] - ref[:, :3]).max()) for r in runs[(scen, name)])
            cell[name] = st
            c = st["cpu"]
            print(f"| S{scen} | {name} | {st['p50']:.3f} | {st['p99']:.3f} | {st['max']:.3f} | {c['p50']:.3f} | "
                  f"{c['p99']:.3f} | {c['max']:.3f} | {st['it_p50']:.0f} / {st['it_p99']:.0f} / {st['it_max']} | "
                  f"{st['not_converged']}/{st['n']} | {st['dev_m']:.1e} | {st['behaviour']} |")
        out["main"][f"S{scen}"] = cell
        goal_rows.append((scen, cell))
    print("\n## Goals (issue 16): PANOC against the fastest baseline of this run\n")
    print("| scen | clock | PANOC p50 / p99 / max [ms] | fastest baseline at p50 | its p50 | p50 ratio (goal >= 3) |"
          " fastest at p99 | its p99 | p99 ratio (goal >= 2) | tail goal (p99 <= 1, max <= 2) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    baselines = [n for n in names if n not in ("panoc", "panoc_mem10")]
    ok = True
    for scen, cell in goal_rows:
        for clock in ("wall", "cpu"):
            def g(n: str, k: str, clock: str = clock, cell: dict[str, Any] = cell) -> float:
                return float(cell[n][k] if clock == "wall" else cell[n]["cpu"][k])
            b50 = min(baselines, key=lambda n: g(n, "p50"))
            b99 = min(baselines, key=lambda n: g(n, "p99"))
            r50, r99 = g(b50, "p50") / g("panoc", "p50"), g(b99, "p99") / g("panoc", "p99")
            tail = g("panoc", "p99") <= 1.0 and g("panoc", "max") <= 2.0
            same = all(cell[n]["dev_m"] <= 1e-4 for n in names)
            ok &= clock == "wall" or (tail and r50 >= 3.0 and r99 >= 2.0 and same)
            print(f"| S{scen} | {clock} | {g('panoc', 'p50'):.3f} / {g('panoc', 'p99'):.3f} / {g('panoc', 'max'):.3f} | "
                  f"{b50} {g(b50, 'p50'):.3f} | {cell[b50]['it_p50']:.0f} | {r50:.1f}x | "
                  f"{b99} {g(b99, 'p99'):.3f} | {cell[b99]['it_p99']:.0f} | {r99:.1f}x | {'met' if tail else 'NOT met'} |")
    print(f"\nall closed loops within 1e-4 m of PANOC's; goals met on the CPU clock: {ok}\n")
    sys.stdout.flush()

    if args.no_scaling:
        if args.json:
            args.json.write_text(json.dumps(out, indent=2) + "\n")
        return 0
    horizons = (13, 26) if args.quick else (13, 26, 52)
    print("## Scaling with horizon N and obstacle slots N_o\n")
    print("| solver | scen | N | N_o | wall p50 [ms] | p99 | max | CPU p99 | iters p50 | p50 / p50(N=26,N_o=2) |"
          " build [s] | behaviour |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for solver in ("panoc", "fatrop_ms"):
        rows = []
        for n_h in horizons:
            for n_o in (2, 8):
                cfg = base.model_copy(update={"horizon": n_h, "n_obstacles": n_o})
                mpc, build_s = build(cfg, solver)
                for scen in ("1", "3"):
                    st = stats([run_scenario(scen, mpc=mpc) for _ in range(args.reps)])
                    rows.append(dict(solver=solver, scen=scen, N=n_h, N_o=n_o, build_s=build_s, **st))
                build_s = 0.0
        for r in rows:
            ref_row = next(q for q in rows if q["scen"] == r["scen"] and q["N"] == 26 and q["N_o"] == 2)
            r["ratio"] = r["p50"] / ref_row["p50"]
            print(f"| {r['solver']} | S{r['scen']} | {r['N']} | {r['N_o']} | {r['p50']:.3f} | {r['p99']:.3f} | "
                  f"{r['max']:.3f} | {r['cpu']['p99']:.3f} | {r['it_p50']:.0f} | {r['ratio']:.2f} | "
                  f"{r['build_s']:.1f} | {r['behaviour']} |")
        out["scaling"].extend(rows)
        sys.stdout.flush()
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
