"""Benchmark: the parking-garage mission in lockstep, and where the wall time goes.

Runs `aerograsp run missions/parking_garage.yaml` in-process (embedded simulator, lockstep), first
as flown (the headline real-time factor), then again with timers around the MPC solve, the physics
step, the camera rendering and the perception pipeline; everything else (autopilot emulation, MAVLink encode/decode, UDP/TCP, asyncio, planner, log) is
"rest". Baseline, measured in the same run: the same world stepped by physics alone (no autopilot,
no link, no camera), whose real-time factor bounds what lockstep can reach.

    .venv/bin/python benchmarks/mission.py [--mission FILE] [--seed N]
    .venv/bin/python benchmarks/mission.py --scaling   # + wall time vs world solids and MPC N_o
    .venv/bin/python benchmarks/mission.py --split     # + what the "rest" is made of (nested timers)

Scaling (issue 16 goal 5): the same mission with extra solids (small boxes east of the garage,
away from every leg, each also given to the MPC as an obstacle ellipse) for 12, 50 and 200 solids,
and with the MPC's obstacle slots N_o = 2, 4, 8; wall time and its ratio to the 12-solid, N_o = 2 run.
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
    from hil_sim.px4.flight_stack import TrajectorySetpoint
    from hil_sim.px4.vehicle import px4_simulation

    with px4_simulation(world, seed=0) as sim:
        sim.flight.arm()
        x, y, _ = mission.home.position_m
        sim.flight.set_setpoint(TrajectorySetpoint.position((x, y, 1.5)))
        t0 = time.perf_counter()
        sim.step_for(duration_s)
        return duration_s / (time.perf_counter() - t0)


def with_extra_solids(mission: Any, world: Any, n_solids: int) -> tuple[Any, Any]:
    """The mission and world with boxes added on a grid east of the garage until it holds n_solids."""
    from gcs.mission.schema import Obstacle as MpcObstacle
    from hil_sim.config.sim import BoxObstacle

    have = len(world.world.obstacles)
    extra_sim, extra_mpc = [], []
    for k in range(max(0, n_solids - have)):
        x, y = 20.0 + 1.5 * (k % 20), -15.0 + 1.5 * (k // 20)
        extra_sim.append(BoxObstacle(shape="box", name=f"extra_{k}", position_m=(x, y, 0.5), size_m=(0.4, 0.4, 1.0)))
        extra_mpc.append(MpcObstacle(name=f"extra_{k}", center_m=(x, y), semi_axes_m=(0.2, 0.2)))
    w = world.model_copy(update={"world": world.world.model_copy(
        update={"obstacles": (*world.world.obstacles, *extra_sim)})})
    m = mission.model_copy(update={"obstacles": (*mission.obstacles, *extra_mpc)})
    return m, w


def fly(mission: Any, world: Any, opts: argparse.Namespace) -> tuple[int, dict[str, Any], float]:
    """One lockstep mission in-process: exit code, summary, wall time [s]."""
    import json

    from gcs import composition
    from gcs.flight import app
    from gcs.flight.options import RunOptions

    with tempfile.TemporaryDirectory() as tmp:
        options = RunOptions(opts.mission, lockstep=True, log_dir=Path(tmp) / "log", seed=opts.seed, no_plots=True)
        t0 = time.perf_counter()
        rc = asyncio.run(app.fly(mission, options, composition.embedded_factory(world)))
        wall = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / "log" / "summary.json").read_text())
    return rc, summary, wall


def scaling(mission: Any, world: Any, opts: argparse.Namespace) -> None:
    """Wall time vs world solids (12, 50, 200) and MPC N_o (2, 4, 8), ratio to the first row."""
    print("\n## Scaling: mission wall time vs world solids and MPC obstacle slots N_o\n")
    print("| solids | N_o | exit | success | vehicle s | wall s | real-time factor | MPC p50 / p99 ms | wall / first |")
    print("|---|---|---|---|---|---|---|---|---|")
    first = None
    for n_solids, n_o in ((12, 2), (50, 2), (200, 2), (12, 4), (12, 8)):
        m, w = with_extra_solids(mission, world, n_solids)
        m = m.model_copy(update={"mpc": m.mpc.model_copy(update={"n_obstacles": n_o})})
        TIMES.clear()
        COUNTS.clear()
        rc, s, wall = fly(m, w, opts)
        first = first or wall
        q = s.get("mpc_solve_ms") or {}
        mpc_ms = f"{q.get('p50') or float('nan'):.2f} / {q.get('p99') or float('nan'):.2f}"
        print(f"| {max(n_solids, len(world.world.obstacles))} | {n_o} | {rc} | {s['success']} | "
              f"{s['mission_time_s']:.1f} | {wall:.1f} | {s['mission_time_s'] / wall:.2f} | {mpc_ms} | "
              f"{wall / first:.2f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=Path, default=ROOT / "missions" / "parking_garage.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scaling", action="store_true", help="also the solids / N_o scaling table (5 more missions)")
    ap.add_argument("--split", action="store_true",
                    help="also split the rest (nested timers: their own cost lowers the real-time factor by 1-2 %%)")
    opts = ap.parse_args()

    from gcs import composition
    from gcs.mpc import TrajectoryMpc
    from gcs.perception import PerceptionPipeline
    from hil_sim.physics.simulation import Simulation

    mission, world = composition.load_with_sim(opts.mission)
    base_before = physics_baseline(mission, world)
    # the headline: the mission as operators fly it, no timer inside (the timers cost 5-8 %)
    rc_clean, summary_clean, wall_clean = fly(mission, world, opts)
    _timed(TrajectoryMpc, "solve", "mpc")
    _timed(Simulation, "step", "physics")
    _timed(Simulation, "render_camera", "rendering")
    _timed(PerceptionPipeline, "process", "perception")
    from gcs.flightlog.signals import SignalWriter
    from gcs.planner.runner import MissionRunner
    from hil_sim.px4.autopilot import Autopilot
    from mavlink_dialect.codec import MavCodec

    _timed(Autopilot, "tick", "autopilot")  # commander, flight-stack sync, telemetry streams (sim side)
    _timed(MavCodec, "feed", "decode")  # MAVLink parsing, both ends
    _timed(MavCodec, "encode", "encode")
    _timed(MissionRunner, "step", "planner*")  # includes its MPC solves
    _timed(SignalWriter, "write", "csv log")
    # inside "rest" (sync calls only; each may include decode/encode above): what the rest is made of
    from aerocommon.transport.udp import UdpTransport
    from gcs.flight.executor import CommandExecutor
    from gcs.link.connection import MavConnection
    from gcs.vehicle.proxy import Vehicle
    from hil_sim.server.server import SimServer

    splits = ((MavConnection, "feed", "gcs rx"), (Vehicle, "_on_message", "vehicle proxy"),
              (CommandExecutor, "execute", "gcs tx"), (SimServer, "_flush", "sim tx"),
              (Autopilot, "handle", "sim rx"), (UdpTransport, "send", "udp send"),
              (UdpTransport, "_on_readable", "udp recv"))
    for owner, name, key in splits if opts.split else ():
        _timed(owner, name, key)
    rc, summary, wall = fly(mission, world, opts)  # the same run with the timers: where the time goes
    # the baseline before and after the missions, so a change in machine load shows as their spread
    base_after = physics_baseline(mission, world)
    base_rtf = 0.5 * (base_before + base_after)
    vt = summary_clean["mission_time_s"]
    print(f"\nmission {mission.name}: exit {rc_clean}, success {summary_clean['success']}, vehicle time {vt:.1f} s, "
          f"wall {wall_clean:.1f} s, real-time factor {vt / wall_clean:.2f} (with the timers below: wall "
          f"{wall:.1f} s, {summary['mission_time_s'] / wall:.2f}; same run: {summary['mission_time_s'] == vt})")
    q = summary_clean.get("mpc_solve_ms") or {}
    print(f"garage MPC solve (wall, N = {mission.mpc.horizon}, N_o = {mission.mpc.n_obstacles}): p50 {q.get('p50')} ms, "
          f"p99 {q.get('p99')} ms, max {q.get('max')} ms (goal p99 <= 1, max <= 2)")
    print(f"baseline (physics alone, same world): real-time factor {base_rtf:.1f} "
          f"(before {base_before:.1f}, after {base_after:.1f}); mission / baseline = {vt / wall_clean / base_rtf:.3f}\n")
    rtf = vt / wall_clean
    print("## Issue 16 goal 1: the whole mission (lockstep, camera, MAVLink over a real link)\n")
    print("| row | measured | goal | met |")
    print("|---|---|---|---|")
    print(f"| x real time | {rtf:.2f} | >= 8 | {'yes' if rtf >= 8.0 else 'no'} |")
    print(f"| / physics alone (same run) | {rtf / base_rtf:.3f} | >= 0.4 | {'yes' if rtf / base_rtf >= 0.4 else 'no'} |")
    print(f"| physics alone, x real time | {base_rtf:.1f} | (baseline) | |\n")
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
    if not opts.split:
        return _after_tables(opts, mission, world)
    print("\nInside rest (nested timers; gcs rx and sim tx include their decode / encode above):\n")
    print(f"| {'part':<13} | {'calls':>7} | {'total s':>8} | {'share':>6} | {'per call us':>11} | what |")
    print(f"|{'-' * 15}|{'-' * 9}|{'-' * 10}|{'-' * 8}|{'-' * 13}|------|")
    for key, what in (("gcs rx", "MavConnection.feed: decode, tlog, dispatch"), ("vehicle proxy", "state updates"),
                      ("gcs tx", "setpoints and commands"), ("sim tx", "SimServer._flush: limiter, encode, pack"),
                      ("sim rx", "Autopilot.handle"), ("udp send", "sendto, both ends"),
                      ("udp recv", "recvfrom, both ends")):
        n = COUNTS[key]
        print(f"| {key:<13} | {n:>7} | {TIMES[key]:>8.2f} | {TIMES[key] / wall:>6.1%} | "
              f"{1e6 * TIMES[key] / max(n, 1):>11.1f} | {what} |")
    _after_tables(opts, mission, world)


def _after_tables(opts: argparse.Namespace, mission: Any, world: Any) -> None:
    if opts.scaling:
        scaling(mission, world, opts)


if __name__ == "__main__":
    main()
