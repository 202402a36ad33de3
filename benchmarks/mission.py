"""Benchmark: the parking-garage mission in lockstep, and where the wall time goes.

Runs `aerograsp run missions/parking_garage.yaml` in-process (embedded simulator, lockstep) with
timers around the MPC solve, the physics step, the camera rendering and the perception pipeline;
everything else (autopilot emulation, MAVLink encode/decode, UDP/TCP, asyncio, planner, log) is
"rest". Baseline, measured in the same run: the same world stepped by physics alone (no autopilot,
no link, no camera), whose real-time factor bounds what lockstep can reach.

    .venv/bin/python benchmarks/mission.py [--mission FILE] [--seed N]
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TIMES: dict[str, float] = defaultdict(float)
COUNTS: dict[str, int] = defaultdict(int)


def _timed(owner: Any, name: str, key: str) -> None:
    orig: Callable[..., Any] = getattr(owner, name)

    def wrapper(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return orig(*a, **k)
        finally:
            TIMES[key] += time.perf_counter() - t0
            COUNTS[key] += 1

    setattr(owner, name, wrapper)


def physics_baseline(mission: Any, world: Any, duration_s: float = 10.0) -> float:
    """Real-time factor of the bare physics (hover setpoint) on the mission's world."""
    from hil_sim.flight_stack import TrajectorySetpoint
    from hil_sim.simulation import Simulation

    with Simulation(world, seed=0) as sim:
        sim.flight.arm()
        x, y, _ = mission.home.position_m
        sim.flight.set_setpoint(TrajectorySetpoint.position((x, y, 1.5)))
        t0 = time.perf_counter()
        sim.step_for(duration_s)
        return duration_s / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=Path, default=ROOT / "missions" / "parking_garage.yaml")
    ap.add_argument("--seed", type=int, default=0)
    opts = ap.parse_args()

    from gcs import app, composition
    from gcs.mpc import TrajectoryMpc
    from gcs.perception import PerceptionPipeline
    from hil_sim.simulation import Simulation

    mission, world = composition.load_with_sim(opts.mission)
    base_rtf = physics_baseline(mission, world)
    _timed(TrajectoryMpc, "solve", "mpc")
    _timed(Simulation, "step", "physics")
    _timed(Simulation, "render_camera", "rendering")
    _timed(PerceptionPipeline, "process", "perception")
    from gcs.flightlog.signals import SignalWriter
    from gcs.mission.runner import MissionRunner
    from hil_sim.autopilot import Autopilot
    from mavlink_dialect.codec import MavCodec

    _timed(Autopilot, "tick", "autopilot")  # commander, flight-stack sync, telemetry streams (sim side)
    _timed(MavCodec, "feed", "decode")  # MAVLink parsing, both ends
    _timed(MavCodec, "encode", "encode")
    _timed(MissionRunner, "step", "planner*")  # includes its MPC solves
    _timed(SignalWriter, "write", "csv log")
    with tempfile.TemporaryDirectory() as tmp:
        args = argparse.Namespace(mission=opts.mission, connect=None, speed=None, lockstep=True,
                                  log_dir=Path(tmp) / "log", summary=None, seed=opts.seed, no_plots=True)
        t0 = time.perf_counter()
        rc = asyncio.run(app.fly(mission, args, composition.embedded_factory(world)))
        wall = time.perf_counter() - t0
        import json

        summary = json.loads((Path(tmp) / "log" / "summary.json").read_text())
    vt = summary["mission_time_s"]
    print(f"\nmission {mission.name}: exit {rc}, success {summary['success']}, vehicle time {vt:.1f} s, "
          f"wall {wall:.1f} s, real-time factor {vt / wall:.2f}")
    print(f"baseline (physics alone, same world): real-time factor {base_rtf:.1f}; "
          f"mission / baseline = {vt / wall / base_rtf:.3f}\n")
    # disjoint top-level parts; mpc, perception and csv log run inside planner*
    rest = wall - sum(TIMES[k] for k in ("planner*", "physics", "rendering", "autopilot", "decode", "encode"))
    print(f"| {'part':<11} | {'calls':>7} | {'total s':>8} | {'share':>6} | {'per call ms':>11} |")
    print(f"|{'-' * 13}|{'-' * 9}|{'-' * 10}|{'-' * 8}|{'-' * 13}|")
    for key in ("mpc", "planner*", "physics", "rendering", "perception", "autopilot", "decode", "encode", "csv log"):
        n = COUNTS[key]
        print(f"| {key:<11} | {n:>7} | {TIMES[key]:>8.2f} | {TIMES[key] / wall:>6.1%} | "
              f"{1e3 * TIMES[key] / max(n, 1):>11.3f} |")
    print(f"| {'rest':<11} | {'':>7} | {rest:>8.2f} | {rest / wall:>6.1%} | {'':>11} |")
    print("\nplanner* = MissionRunner.step, which includes mpc and csv log (perception runs in on_frame);")
    print("rest = UDP/TCP, asyncio, the vehicle proxy's state updates, lockstep waits, frame transfer")


if __name__ == "__main__":
    main()
