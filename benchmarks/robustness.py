"""Benchmark (issue 11): the parking garage in gusts with a biased load cell, per low-level mode.

Each seed draws a steady wind (1-2 m/s, random heading) with 1 m/s gusts and a load-cell bias in
[-0.5, 0.5] N with 0.05 N noise; the same draws are flown with `control.low_level: px4_velocity`
and `paper`. Every flight is `aerograsp run` in a subprocess on the bundled simulator (lockstep), judged
by its summary and signal table. Printed per mode: success rate, contact force mean/max, minimum
clearance, altitude error after the lift (mean |z - z_hold| over the release hold, payload hanging),
mission and wall time, and the abort kinds.

    .venv/bin/python benchmarks/robustness.py [--seeds 20] [--jobs 2] [--modes px4_velocity paper]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import random
import statistics
import subprocess
import sys
import tempfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
GARAGE = ROOT / "missions" / "parking_garage.yaml"


def variant(seed: int, mode: str) -> dict[str, Any]:
    """The garage with this seed's wind, gusts and load-cell bias, flown in `mode`."""
    rng = random.Random(seed)
    m: dict[str, Any] = yaml.safe_load(GARAGE.read_text())
    speed, heading = rng.uniform(1.0, 2.0), rng.uniform(-math.pi, math.pi)
    m["sim"]["wind"] = {"steady_m_s": [round(speed * math.cos(heading), 3), round(speed * math.sin(heading), 3), 0.0],
                        "gust_std_m_s": 1.0, "gust_tau_s": 2.0}
    m["sim"]["load_cell"] = {"bias_n": round(rng.uniform(-0.5, 0.5), 3), "noise_std_n": 0.05}
    m["control"] = {"low_level": mode}
    m["name"] = f"garage_robust_{mode}_{seed}"
    return m


def altitude_error_after_lift(signals: Path) -> float | None:
    """Mean |z - z_hold| over the release phase [m]: the hold at the height where the release began, with
    the weighed payload hanging until it stands on the ground (the low level's altitude hold after lift)."""
    if not signals.is_file():
        return None
    z0: float | None = None
    errs = []
    with signals.open() as fh:
        for row in csv.DictReader(fh):
            if row["phase"] != "release":
                continue
            z = float(row["z_m"])
            z0 = z if z0 is None else z0
            errs.append(abs(z - z0))
    return statistics.fmean(errs) if errs else None


def fly(seed: int, mode: str, work: Path) -> dict[str, Any]:
    m = variant(seed, mode)
    path = work / f"{m['name']}.yaml"
    path.write_text(yaml.safe_dump(m, sort_keys=False))
    log, summary = work / f"{m['name']}-log", work / f"{m['name']}.json"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(log), "--summary",
                           str(summary), "--seed", str(seed)], capture_output=True, text=True, cwd=ROOT,
                          timeout=1800, check=False)
    s: dict[str, Any] = json.loads(summary.read_text()) if summary.is_file() else {}
    s["exit_code"] = proc.returncode
    s["seed"], s["mode"] = seed, mode
    s["alt_err_m"] = altitude_error_after_lift(log / "signals.csv")
    return s


def _mean(vals: list[float | None]) -> str:
    v = [x for x in vals if x is not None]
    return f"{statistics.fmean(v):.3f}" if v else "-"


def _max(vals: list[float | None]) -> str:
    v = [x for x in vals if x is not None]
    return f"{max(v):.3f}" if v else "-"


def _min(vals: list[float | None]) -> str:
    v = [x for x in vals if x is not None]
    return f"{min(v):.3f}" if v else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--modes", nargs="+", default=["px4_velocity", "paper"])
    ap.add_argument("--json", type=Path, help="also write every run's summary here")
    args = ap.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with tempfile.TemporaryDirectory(prefix="robustness-") as tmp, ThreadPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(lambda sm: fly(sm[0], sm[1], Path(tmp)), [(s, m) for s in seeds for m in args.modes]))
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))
    table = Table(title=f"parking garage, gusts 1 m/s + steady 1-2 m/s, load-cell bias +-0.5 N; seeds {seeds.start}.."
                        f"{seeds.stop - 1}")
    for col in ("low level", "success", "F mean [N]", "F max [N]", "min clearance [m]", "collisions",
                "alt err after lift [m]", "mission [s]", "wall [s]", "aborts"):
        table.add_column(col)
    for mode in args.modes:
        rs = [r for r in runs if r["mode"] == mode]
        ok = [r for r in rs if r.get("success")]
        aborts = Counter(r.get("abort_kind") or "?" for r in rs if not r.get("success"))
        table.add_row(mode, f"{len(ok)}/{len(rs)}", _mean([r.get("contact_force_mean_n") for r in ok]),
                      _max([r.get("contact_force_max_n") for r in ok]),
                      _min([r.get("min_obstacle_clearance_m") for r in rs]),
                      str(sum(int(r.get("collisions") or 0) for r in rs)), _mean([r.get("alt_err_m") for r in ok]),
                      _mean([r.get("mission_time_s") for r in ok]), _mean([r.get("wall_time_s") for r in rs]),
                      ", ".join(f"{k} {v}" for k, v in aborts.items()) or "-")
    Console(width=200).print(table)
    for r in runs:
        if not r.get("success"):
            print(f"seed {r['seed']} {r['mode']}: exit {r['exit_code']}: {r.get('aborted_reason')}")


if __name__ == "__main__":
    main()
