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

from hil_sim.config.sim import PhysicsConfig, SimConfig
from hil_sim.px4.flight_stack import TrajectorySetpoint
from hil_sim.px4.vehicle import Px4Simulation, px4_simulation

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


def _run(sim: Px4Simulation, duration_s: float) -> float:
    t0 = time.perf_counter()
    sim.step_for(duration_s)
    return time.perf_counter() - t0


def physics_rows(duration_s: float, physics_hz: int) -> list[Row]:
    """Hovering and flying (circle at 2 m/s) without the camera."""
    cfg = SimConfig(physics=PhysicsConfig(physics_hz=physics_hz, control_hz=250 if physics_hz % 250 == 0 else 100))
    rows: list[Row] = []
    with px4_simulation(cfg, seed=0, egl=False) as sim:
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
    with px4_simulation(cfg, seed=0, egl=False) as sim:
        x0, y0, _ = sim.truth().position_m
        sim.flight.arm()
        sim.flight.set_setpoint(TrajectorySetpoint.position((x0, y0, 1.5), 0.0))
        sim.step_for(4.0)
        sim.flight.set_setpoint(TrajectorySetpoint(position_m=(float("nan"), 0.0, 1.5), velocity_m_s=(1.0, float("nan"), float("nan"))))
        wall = _run(sim, duration_s)
    return [(f"sim garage ({len(cfg.world.obstacles)} obstacles), 1 m/s", duration_s, wall)]


# ---- autopilot unit: camera rendering and the full MAVLink server (lockstep / unthrottled) ----------

def camera_rows(duration_s: float, physics_hz: int) -> tuple[list[Row], list[tuple[str, str, int, float]]]:
    """Hovering while rendering the D435-like camera at 320x240 / 640x480 and 15 / 30 Hz.

    Returns the RTF rows and (case, renderer, frames, ms per frame) rows.
    """
    from gcs.perception.config import CameraConfig

    rows: list[Row] = []
    per_frame: list[tuple[str, str, int, float]] = []
    for (w, h) in ((320, 240), (640, 480)):
        for rate in (15.0, 30.0):
            cam = CameraConfig(width_px=w, height_px=h, rate_hz=rate)
            cfg = SimConfig(physics=PhysicsConfig(physics_hz=physics_hz, control_hz=250 if physics_hz % 250 == 0 else 100),
                            camera=cam)
            with px4_simulation(cfg, seed=0) as sim:
                sim.flight.arm()
                sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, 0.0, 2.0), 0.0))
                sim.step_for(3.0)
                sim.render_camera()  # warm-up (renderer construction)
                n_steps = round(duration_s * physics_hz)
                every = max(1, round(physics_hz / rate))
                render_s = 0.0
                frames = 0
                t0 = time.perf_counter()
                for k in range(n_steps):
                    sim.step()
                    if k % every == 0:
                        r0 = time.perf_counter()
                        sim.render_camera()
                        render_s += time.perf_counter() - r0
                        frames += 1
                wall = time.perf_counter() - t0
                name = f"sim hover + camera {w}x{h} @ {rate:g} Hz"
                rows.append((name, duration_s, wall))
                renderer = "EGL" if getattr(sim, "egl_loaded", False) else "TinyRenderer"
                per_frame.append((f"{w}x{h} @ {rate:g} Hz", renderer, frames, 1000.0 * render_s / max(frames, 1)))
    return rows, per_frame


def server_rows(duration_s: float) -> list[Row]:
    """The whole simulator server over UDP loopback: Px4Simulation + autopilot telemetry (~400 msg/s) + a GCS.

    * lockstep: a GCS grants 20 ms ticks (UG_SIM_LOCKSTEP) and waits for each echo, streaming a
      body-velocity setpoint per tick (hovering: zero velocity; flying: 2 m/s forward, turning);
    * unthrottled (``speed=inf``): the server runs as fast as it can while the GCS only listens.
    """
    import asyncio
    import socket

    from hil_sim.server.server import SimServer
    from mavlink_dialect.codec import MavCodec

    def gcs(port_sock: socket.socket, fly: bool, lockstep: bool, srv: SimServer) -> float:
        codec = MavCodec(255, 190)
        port_sock.settimeout(2.0)
        _, peer = port_sock.recvfrom(65536)

        def send(msg) -> None:
            port_sock.sendto(codec.encode(msg), peer)

        def grant_until(t_us: int, sp: tuple[float, float, float, float]) -> None:
            send(codec.mav.set_position_target_local_ned_encode(0, 1, 1, 8, 0x05C7, 0, 0, 0, sp[0], sp[1], sp[2], 0, 0, 0, 0, sp[3]))
            send(codec.mav.ug_sim_lockstep_encode(1, 1, t_us, 0))
            while True:
                data, _ = port_sock.recvfrom(65536)
                for m in codec.feed(data):
                    if m.get_type() == "UG_SIM_LOCKSTEP" and m.time_usec >= t_us - 1000:
                        return

        t_us = 0
        for _ in range(10):  # stream setpoints, then OFFBOARD + arm, climb 2 s
            t_us += 20_000
            grant_until(t_us, (0, 0, 0, 0))
        send(codec.mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
        send(codec.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        for _ in range(100):
            t_us += 20_000
            grant_until(t_us, (0, 0, -1.0, 0))
        if not lockstep:
            send(codec.mav.ug_sim_lockstep_encode(1, 1, 0, 0))  # release: unthrottled from here
            t0 = time.perf_counter()
            s0 = srv.sim.t_s
            while time.perf_counter() - t0 < duration_s / 20.0:
                try:
                    port_sock.recvfrom(65536)
                except TimeoutError:
                    pass
            return (srv.sim.t_s - s0) / (time.perf_counter() - t0)
        n = round(duration_s / 0.02)
        t0 = time.perf_counter()
        for _ in range(n):
            t_us += 20_000
            sp = (2.0, 0.0, 0.0, 0.3) if fly else (0.0, 0.0, 0.0, 0.0)
            grant_until(t_us, sp)
        return duration_s / (time.perf_counter() - t0)

    async def one(fly: bool, lockstep: bool, preset: str = "ideal") -> float:
        from hil_sim.config.realism import RealismConfig

        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        speed = 1.0 if lockstep else math.inf
        cfg = SimConfig(realism=RealismConfig.model_validate({"preset": preset}))
        async with SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], lockstep=True, speed=speed, camera_port=None) as srv:
            rtf = await asyncio.to_thread(gcs, sock, fly, lockstep, srv)
        sock.close()
        return rtf

    rows: list[Row] = []
    for preset in ("ideal", "px4"):  # px4: sim.realism (issue 12), must cost < 10 % of the RTF
        tag = "" if preset == "ideal" else " [px4]"
        for name, fly, lockstep in (("server lockstep 20 ms, hover", False, True),
                                    ("server lockstep 20 ms, flying", True, True),
                                    ("server unthrottled, hover", False, False)):
            rtf = asyncio.run(one(fly, lockstep, preset))
            rows.append((name + tag, duration_s, duration_s / rtf))
    return rows


def autopilot_rows(duration_s: float) -> list[Row]:
    """Px4Simulation + the sans-IO autopilot at 100 Hz (commander, streams, realism), no sockets: ideal vs px4."""
    from hil_sim.config.realism import RealismConfig
    from hil_sim.px4.autopilot import Autopilot

    rows: list[Row] = []
    for preset in ("ideal", "px4", "px4_gps"):
        cfg = SimConfig(realism=RealismConfig.model_validate({"preset": preset}))
        with px4_simulation(cfg, seed=0, egl=False) as sim:
            ap = Autopilot(sim)
            ap.tick()
            ap.commander.arm(sim.t_s)
            ap.commander.takeoff(sim.t_s, 2.0)
            every = round(0.01 / sim.dt_s)
            for _ in range(round(4.0 / sim.dt_s)):
                sim.step()
                if sim.step_count % every == 0:
                    ap.tick()
                    ap.drain()
            t0 = time.perf_counter()
            for _ in range(round(duration_s / sim.dt_s)):
                sim.step()
                if sim.step_count % every == 0:
                    ap.tick()
                    ap.drain()
            rows.append((f"sim + autopilot hover [{preset}]", duration_s, time.perf_counter() - t0))
    return rows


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
    ap.add_argument("--camera-duration", type=float, default=5.0, help="vehicle seconds per camera case (default 5)")
    ap.add_argument("--no-camera", action="store_true", help="skip the camera cases")
    ap.add_argument("--no-server", action="store_true", help="skip the MAVLink server cases")
    args = ap.parse_args()
    baseline = bare_pybullet(args.duration, args.physics_hz)
    print(f"physics {args.physics_hz} Hz")
    rows = physics_rows(args.duration, args.physics_hz) + garage_rows(args.duration, args.physics_hz)
    rows += autopilot_rows(args.duration)
    per_frame: list[tuple[str, str, int, float]] = []
    if not args.no_server:
        rows += server_rows(args.duration)
    if not args.no_camera:
        cam_rows, per_frame = camera_rows(args.camera_duration, args.physics_hz)
        rows += cam_rows
    print_table(rows, baseline)
    if per_frame:
        print()
        print(f"{'camera':<20} {'renderer':<13} {'frames':>6} {'ms/frame':>9}")
        for case, renderer, frames, ms in per_frame:
            print(f"{case:<20} {renderer:<13} {frames:6d} {ms:9.1f}")


if __name__ == "__main__":
    main()
