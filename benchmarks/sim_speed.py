"""Simulator speed: real-time factor of the physics (hovering, flying) against bare pybullet.

Run: ``.venv/bin/python benchmarks/sim_speed.py [--duration 20] [--physics-hz 500]``.
Prints a table: vehicle seconds simulated, wall seconds, real-time factor, and the ratio to bare
pybullet stepping one body at the same rate (the baseline, measured in the same run).

Sections: the physics part (``physics_rows``) belongs to the simulator-physics unit; the camera and
lockstep parts are added by the autopilot unit as separate functions returning rows of the same shape.
"""

from __future__ import annotations

import argparse
import math
import time

import pybullet as p

from hil_sim.config import PhysicsConfig, SimConfig
from hil_sim.flight_stack import TrajectorySetpoint
from hil_sim.simulation import Simulation

Row = tuple[str, float, float]  # (case, vehicle seconds, wall seconds)


def bare_pybullet(duration_s: float, physics_hz: int) -> Row:
    """One free body stepped at ``physics_hz`` with nothing else (the baseline)."""
    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(1.0 / physics_hz, physicsClientId=cid)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.1, 0.1, 0.05], physicsClientId=cid)
        p.createMultiBody(1.0, col, basePosition=[0, 0, 1000.0], physicsClientId=cid)
        n = round(duration_s * physics_hz)
        t0 = time.perf_counter()
        for _ in range(n):
            p.stepSimulation(physicsClientId=cid)
        return ("bare pybullet, 1 body", n / physics_hz, time.perf_counter() - t0)
    finally:
        p.disconnect(physicsClientId=cid)


def _run(sim: Simulation, duration_s: float) -> float:
    t0 = time.perf_counter()
    sim.step_for(duration_s)
    return time.perf_counter() - t0


def physics_rows(duration_s: float, physics_hz: int) -> list[Row]:
    """Hovering and flying (circle at 2 m/s) without the camera."""
    cfg = SimConfig(physics=PhysicsConfig(physics_hz=physics_hz, control_hz=250 if physics_hz % 250 == 0 else 100))
    rows: list[Row] = []
    with Simulation(cfg, seed=0, egl=False) as sim:
        sim.flight.arm()
        sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, 0.0, 2.0), 0.0))
        sim.step_for(5.0)
        rows.append(("sim hover, no camera", duration_s, _run(sim, duration_s)))
        t_fly = 0.0
        wall = 0.0
        while t_fly < duration_s:
            a = 0.5 * t_fly
            sim.flight.set_setpoint(TrajectorySetpoint.velocity((2.0 * math.cos(a), 2.0 * math.sin(a), 0.0), yaw_rad=a))
            wall += _run(sim, 0.5)
            t_fly += 0.5
        rows.append(("sim flying 2 m/s, no camera", t_fly, wall))
    return rows


def garage_rows(duration_s: float, physics_hz: int) -> list[Row]:
    """Flying between the obstacles of missions/parking_garage.yaml (clearance and contact checks active)."""
    from pathlib import Path

    import yaml

    path = Path(__file__).resolve().parent.parent / "missions" / "parking_garage.yaml"
    if not path.exists():
        return []
    sim_section = yaml.safe_load(path.read_text())["sim"]
    cfg = SimConfig.model_validate(sim_section)
    cfg = cfg.model_copy(update={"physics": PhysicsConfig(physics_hz=physics_hz, control_hz=cfg.physics.control_hz)})
    with Simulation(cfg, seed=0, egl=False) as sim:
        x0, y0, _ = sim.truth().position_m
        sim.flight.arm()
        sim.flight.set_setpoint(TrajectorySetpoint.position((x0, y0, 1.5), 0.0))
        sim.step_for(4.0)
        sim.flight.set_setpoint(TrajectorySetpoint(position_m=(float("nan"), 0.0, 1.5), velocity_m_s=(1.0, float("nan"), float("nan"))))
        wall = _run(sim, duration_s)
    return [(f"sim garage ({len(cfg.world.obstacles)} obstacles), 1 m/s", duration_s, wall)]


def print_table(rows: list[Row], baseline: Row) -> None:
    base_rtf = baseline[1] / baseline[2]
    print(f"{'case':<34} {'sim s':>7} {'wall s':>7} {'RTF':>8} {'vs bare':>8}")
    for name, sim_s, wall_s in [baseline, *rows]:
        rtf = sim_s / wall_s
        print(f"{name:<34} {sim_s:7.1f} {wall_s:7.2f} {rtf:7.1f}x {rtf / base_rtf:8.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="vehicle seconds per case (default 20)")
    ap.add_argument("--physics-hz", type=int, default=500, help="physics rate (default 500)")
    args = ap.parse_args()
    baseline = bare_pybullet(args.duration, args.physics_hz)
    print(f"physics {args.physics_hz} Hz")
    print_table(physics_rows(args.duration, args.physics_hz) + garage_rows(args.duration, args.physics_hz), baseline)


if __name__ == "__main__":
    main()
