"""Force-control benchmark: closed loop of Fig. 6 on the UG models, variants vs plain Table 2.

Run: .venv/bin/python benchmarks/force_control.py [--seeds 3]
Prints, per contact model and controller variant, the mean over seeds of settle/close time, RMS error
(noisy f_m, from settling to 25 s), max force after settling, min force while jamming, chatter
(total variation of u_T per second) and the RMS ratio against plain Table 2 measured in the same run.
"""

from __future__ import annotations

import argparse
import time
from statistics import mean
from typing import Any

from gcs.force.config import ForceControlConfig
from hil_sim.physics.gripper import UgParams
from scenarios.force import run_force_scenario, scenario_summary

VARIANTS: dict[str, dict[str, Any]] = {
    "Table 2 plain (baseline)": {"shrink_feedforward_m": 0.0},
    "Table 2 + beta feed-forward (default)": {},
    "  + stiffness gain scheduling": {"stiffness_gain_scheduling": True},
    "Table 2 with sign(s)": {"switching": "sign"},
}
CASES = [("shrinking", 0.03, 0), ("shrinking", 0.06, 2), ("eq1", 0.03, 0), ("blend", 0.03, 0)]


def _fmt(v: float | None, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    print(f"{'model':9} {'lag/lat':8} {'variant':38} {'settle':>6} {'close':>6} {'rms N':>7} {'max N':>6} "
          f"{'min jam':>7} {'chatter':>8} {'rms/base':>8}")
    t0 = time.perf_counter()
    for law, lag, lat in CASES:
        base_rms: float | None = None
        for name, upd in VARIANTS.items():
            rows = [scenario_summary(run_force_scenario(ForceControlConfig(**upd), seed=s, ug=UgParams(force_law=law),
                                                        thrust_lag_s=lag, latency_samples=lat))
                    for s in range(args.seeds)]

            def m(key: str, rows: list[dict[str, Any]] = rows) -> float | None:
                vals = [r[key] for r in rows if r[key] is not None]
                return mean(vals) if len(vals) == len(rows) else None

            rms = m("force_rms_error_n")
            if base_rms is None:
                base_rms = rms
            ratio = (rms / base_rms) if (rms is not None and base_rms) else None
            print(f"{law:9} {lag * 1000:3.0f}/{lat * 10:2d}ms {name:38} {_fmt(m('settle_time_s'), '.2f'):>6} "
                  f"{_fmt(m('close_time_s'), '.2f'):>6} {_fmt(rms):>7} {_fmt(m('force_max_n'), '.2f'):>6} "
                  f"{_fmt(m('force_min_during_jam_n'), '.2f'):>7} {_fmt(m('chatter_index'), '.1f'):>8} "
                  f"{_fmt(ratio, '.2f'):>8}")
    n = len(CASES) * len(VARIANTS) * args.seeds
    print(f"\n{n} runs of 25 s simulated in {time.perf_counter() - t0:.1f} s wall")


if __name__ == "__main__":
    main()
