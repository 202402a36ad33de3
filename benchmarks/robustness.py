"""Benchmark (issue 11): the parking garage in gusts with a biased load cell, per low-level mode.

Each seed draws a steady wind (1-2 m/s, random heading) with 1 m/s gusts and a load-cell bias in
[-0.5, 0.5] N with 0.05 N noise; the same draws are flown with `control.low_level: px4_velocity`
and `paper`. Every flight is `aerograsp run` in a subprocess on the bundled simulator (lockstep), judged
by its summary and signal table. Printed per mode: success rate, contact force mean/max, minimum
clearance, altitude error after the lift (mean |z - z_hold| over the release hold, payload hanging),
mission and wall time, and the abort kinds.

Beside them (issue 25, `--measured`, default on): the capacity check on `px4` from thrust measured in
flight (a 0.45 kg payload carried, a 0.9 kg one refused, a 2.3 kg vehicle whose file says 1.84 kg
carrying 0.2 kg), and the force loop against a gripper whose shrink, beta time constant and stiffness
are off by -25 % / +25 % (the controller on its nominal model and its own beta estimate).

    .venv/bin/python benchmarks/robustness.py [--seeds 20] [--jobs 2] [--modes px4_velocity paper] [--no-measured]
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
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
# (name, payload kg, true vehicle kg, expected): the px4 preset's propulsion (36 N, rotor curve 0.35)
CAPACITY_CASES = (("0.45 kg payload", 0.45, 1.84, "delivered"), ("0.9 kg payload", 0.9, 1.84, "refused"),
                  ("2.3 kg vehicle, file 1.84", 0.2, 2.3, "delivered"))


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


def fly_capacity(case: tuple[str, float, float, str], work: Path) -> dict[str, Any]:
    name, payload_kg, vehicle_kg, _ = case
    m: dict[str, Any] = yaml.safe_load(SHORT.read_text())
    m["name"] = "cap_" + "".join(c if c.isalnum() else "_" for c in name)
    m["payload"]["mass_kg"] = m["sim"]["payload"]["mass_kg"] = payload_kg
    m["vehicle"] = {"mass_kg": 1.84, "rotor_curve_factor": 0.35}
    m["sim"]["vehicle"]["mass_kg"] = vehicle_kg
    path = work / f"{m['name']}.yaml"
    path.write_text(yaml.safe_dump(m, sort_keys=False))
    log, summary = work / f"{m['name']}-log", work / f"{m['name']}.json"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(log), "--summary",
                           str(summary), "--seed", "1", "--no-plots"], capture_output=True, text=True, cwd=ROOT,
                          timeout=1800, check=False)
    s: dict[str, Any] = json.loads(summary.read_text()) if summary.is_file() else {}
    s["exit_code"], s["case"] = proc.returncode, case
    return s


def _bounds(s: dict[str, Any], key: str, lo: str, hi: str) -> str:
    if s.get(key) is None:
        return "-"
    return f"{s[key]:.3f} [{s[lo]:.3f}, {s[hi]:.3f}]"


def measured_tables(jobs: int) -> list[Table]:
    """Issue 25's rows: capacity from the measured thrust, and the force loop on a mismatched gripper."""
    from hil_sim.physics.gripper import UgParams  # noqa: PLC0415 (only this part needs the simulator)
    from scenarios.force import run_force_scenario, scenario_summary  # noqa: PLC0415

    with tempfile.TemporaryDirectory(prefix="capacity-") as tmp, ThreadPoolExecutor(jobs) as pool:
        runs = list(pool.map(lambda c: fly_capacity(c, Path(tmp)), CAPACITY_CASES))
    cap = Table(title="capacity on px4 from thrust measured in flight (e2e_short, seed 1)")
    for col in ("case", "expected", "outcome", "vehicle mass [kg]", "F_max [N]", "capacity lo [kg]", "mass warning"):
        cap.add_column(col)
    for r in runs:
        name, _, _, expected = r["case"]
        outcome = "delivered" if r.get("delivered") else f"refused ({r.get('abort_kind')})"
        warn = next((n for n in r.get("thrust_notes", []) if n.startswith("vehicle.mass_kg")), "-")
        cap.add_row(name, expected, outcome, _bounds(r, "vehicle_mass_kg", "vehicle_mass_lo_kg", "vehicle_mass_hi_kg"),
                    _bounds(r, "max_thrust_n", "max_thrust_lo_n", "max_thrust_hi_n"),
                    f"{r['payload_capacity_lo_kg']:.3f}" if r.get("payload_capacity_lo_kg") is not None else "-", warn)
    base = UgParams()
    grip = Table(title="force loop on a gripper off by +-25 % (controller nominal, own beta estimate T 4.3 s)")
    for col in ("plant", "settle after contact [s]", "F rms err [N]", "F min in jam [N]", "F max [N]", "CLOSED at [s]"):
        grip.add_column(col)
    for f in (1.0, 0.75, 1.25):
        for what in (("x_a_u_m",), ("time_constant_s",), ("a1", "a3")) if f != 1.0 else ((),):
            upd = {k: getattr(base, k) * f for k in what}
            run = run_force_scenario(seed=1, duration_s=32.0, ug=base.model_copy(update=upd), beta_model_tau_s=4.3)
            sm = scenario_summary(run)
            settle = sm["settle_time_s"] - run.contact_time_s if sm["settle_time_s"] is not None and \
                run.contact_time_s is not None else None
            grip.add_row("exact" if not what else f"{'/'.join(what)} x {f:g}", _fmt(settle),
                         _fmt(sm["force_rms_error_n"]), _fmt(sm["force_min_during_jam_n"]), _fmt(sm["force_max_n"]),
                         _fmt(run.closed_time_s))
    return [cap, grip]


def _fmt(v: float | None) -> str:
    return f"{v:.3f}" if v is not None else "-"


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
    ap.add_argument("--measured", action=argparse.BooleanOptionalAction, default=True,
                    help="also print issue 25's rows (capacity from measured thrust, mismatched gripper)")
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
    console = Console(width=200)
    console.print(table)
    if args.measured:
        for t in measured_tables(args.jobs):
            console.print(t)
    for r in runs:
        if not r.get("success"):
            print(f"seed {r['seed']} {r['mode']}: exit {r['exit_code']}: {r.get('aborted_reason')}")


if __name__ == "__main__":
    main()
