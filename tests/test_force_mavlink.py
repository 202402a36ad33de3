"""The force loop closed over MAVLink (real UDP on 127.0.0.1) against the bundled simulator.

GCS side: gcs.link.MavConnection + gcs.vehicle.proxy.Vehicle; the force controller runs on each
UG_GRIPPER_STATUS (100 Hz) and sends SET_ATTITUDE_TARGET (level, held yaw, thrust normalised with
the vehicle's MPC_THR_HOVER) at 100 Hz; CLOSE goes out as UG_GRIPPER_COMMAND. The simulator runs in
lockstep (UG_SIM_LOCKSTEP grants), so the run is deterministic and faster than real time.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass, field
from typing import Any

import pytest

from aerocommon.frames import quat_from_yaw
from aerocommon.px4 import Px4Mode
from gcs.force import ForceControlConfig, ForceController, GraspVerdict, PayloadWeigher, ThrustMapConfig
from gcs.link import MavConnection
from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_enu_msg
from gcs.vehicle.proxy import Vehicle
from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import PayloadConfig, SimConfig
from hil_sim.physics.gripper import UgParams
from hil_sim.server.server import SimServer
from mavlink_dialect.codec import dialect

PAYLOAD_XY = (0.0, -1.0)


@dataclass
class MavRun:
    contact_t_s: float = math.nan
    close_t_s: float = math.nan
    closed_t_s: float = math.nan
    forces_n: list[tuple[float, float]] = field(default_factory=list)   # (t, f_m) while in force mode
    attached: bool = False
    verdict: GraspVerdict = GraspVerdict.PENDING
    mass_kg: float = math.nan
    faults: list[str] = field(default_factory=list)


class Lockstep:
    """Grants vehicle time to the simulator and waits for its echo."""

    def __init__(self, conn: MavConnection) -> None:
        self.conn = conn
        self.echo_t_us = 0
        self._evt = asyncio.Event()
        conn.add_listener(self._on_echo, "UG_SIM_LOCKSTEP")

    def _on_echo(self, msg: Any) -> None:
        self.echo_t_us = max(self.echo_t_us, int(msg.time_usec))
        self._evt.set()

    async def advance(self, t_s: float) -> None:
        t_us = round(t_s * 1e6)
        for _ in range(20):
            self.conn.send(self.conn.mav.ug_sim_lockstep_encode(1, 1, t_us, 0))
            try:
                async with asyncio.timeout(1.0):
                    while self.echo_t_us < t_us:
                        self._evt.clear()
                        await self._evt.wait()
                break
            except TimeoutError:
                continue
        await asyncio.sleep(0)   # let telemetry queued with the echo arrive


async def _fly(time_constant_s: float) -> MavRun:
    run = MavRun()
    # ideal: this harness flies the world frame's coordinates on the raw estimate (no mission frame, no
    # estimate filter); the mission's force mode on `px4` is covered by the end-to-end flights
    cfg = SimConfig(payload=PayloadConfig(mass_kg=0.2, position_m=(*PAYLOAD_XY, 0.0)),
                    gripper=UgParams(time_constant_s=time_constant_s), realism=RealismConfig(preset="ideal"))
    conn = await MavConnection.open("udpin:127.0.0.1:0")
    port = conn.transport.local_address[1]
    srv = SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], lockstep=True, camera_port=None, seed=7)
    await srv.start()
    tasks: set[asyncio.Task[Any]] = set()
    try:
        conn.start()
        clock = Lockstep(conn)
        vehicle = Vehicle(conn)
        await clock.advance(0.05)
        await vehicle.wait_connected(timeout_s=10.0)
        hover = float((await vehicle.get_param("MPC_THR_HOVER")).value)
        await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100.0)
        t = 0.1
        await clock.advance(t)
        z_ground = vehicle.state.altitude_m              # body origin when the membrane touches ground
        top_z = cfg.payload.height_m
        mass = cfg.vehicle.mass_kg
        ctl = ForceController(ForceControlConfig(empty_mass_kg=mass),
                              ThrustMapConfig(empty_mass_kg=mass, hover_thrust=hover))

        def send_velocity(goal: tuple[float, float, float], vz_cap: float = 0.5) -> None:
            p = vehicle.state.position_enu_m
            v = [max(-0.8, min(0.8, 1.2 * (goal[i] - p[i]))) for i in range(3)]
            v[2] = max(-vz_cap, min(vz_cap, v[2]))
            conn.send(velocity_enu_msg(conn.mav, Target(), int(t * 1000), v, yaw_rad=0.0))

        # take off and fly over the payload with velocity setpoints (MPC stand-in)
        for _ in range(10):
            send_velocity((0.0, 0.0, z_ground + 0.6))
            t += 0.02
            await clock.advance(t)
        await vehicle.arm()
        await vehicle.set_mode(Px4Mode.OFFBOARD)
        goal = (PAYLOAD_XY[0], PAYLOAD_XY[1], z_ground + top_z + 0.4)
        while t < 4.0 or math.dist(vehicle.state.position_enu_m, goal) > 0.03:
            send_velocity(goal)
            t += 0.02
            await clock.advance(t)
            assert t < 20.0, "did not reach the point above the payload"
        # descend until the open membrane is 6 cm above the payload (the harness reads the membrane's
        # geometry from the simulator's truth; a mission knows it from its configuration)
        while srv.sim.truth().membrane_bottom_m[2] > top_z + 0.06:
            send_velocity((PAYLOAD_XY[0], PAYLOAD_XY[1], z_ground), vz_cap=0.15)
            t += 0.02
            await clock.advance(t)
            assert t < 30.0, "descent did not reach the payload"

        # force mode: attitude + thrust at 100 Hz on each gripper status
        q_level = quat_from_yaw(0.0)
        ctl.reset(vehicle.state.t_s)
        t_enter, last_f_t = vehicle.state.t_s, -1.0
        while True:
            s = vehicle.state
            g = s.gripper
            new = math.isfinite(g.t_s) and g.t_s > last_f_t
            last_f_t = g.t_s if new else last_f_t
            cmd = ctl.step(s.t_s, g.force_n if new else None, s.altitude_m, float(s.velocity_enu_m_s[2]),
                           beta=g.beta, gripper_state=g.state, f_m_t_s=g.t_s if new else None)
            if cmd.fault is not None:
                run.faults.append(cmd.fault)
                break
            conn.send(attitude_thrust_msg(conn.mav, Target(), int(s.t_s * 1000), q_level, cmd.thrust_norm))
            if cmd.contact and math.isnan(run.contact_t_s):
                run.contact_t_s = s.t_s - t_enter
            if cmd.close_gripper and math.isnan(run.close_t_s):
                run.close_t_s = s.t_s - t_enter
                task = asyncio.create_task(vehicle.gripper("close"))
                tasks.add(task)
            if cmd.contact and new:
                run.forces_n.append((s.t_s - t_enter, g.force_n))
            if cmd.closed:
                run.closed_t_s = s.t_s - t_enter
                break
            t += 0.01
            await clock.advance(t)
            assert t - t_enter < 10.0 + 5.0 * time_constant_s, f"no CLOSED (phase {cmd.phase})"
        t += 0.05
        await clock.advance(t)
        run.attached = bool(vehicle.state.gripper.payload_attached)

        # lift with velocity setpoints and weigh from the load cell
        weigher = PayloadWeigher(ctl.config.grasp_min_weight_n, ctl.config.weigh_time_s)
        z_goal = vehicle.state.altitude_m + 0.4
        while vehicle.state.altitude_m < z_goal - 0.03:
            send_velocity((PAYLOAD_XY[0], PAYLOAD_XY[1], z_goal), vz_cap=0.3)
            t += 0.02
            await clock.advance(t)
            assert t < 80.0
        weigher.start(vehicle.state.t_s)
        last_f_t = -1.0
        t_weigh = t
        while weigher.result.verdict is GraspVerdict.PENDING:
            send_velocity((PAYLOAD_XY[0], PAYLOAD_XY[1], z_goal))
            t += 0.01
            await clock.advance(t)
            assert t - t_weigh < 5.0, "no weighing verdict"
            g = vehicle.state.gripper
            if g.t_s > last_f_t:
                last_f_t = g.t_s
                weigher.update(g.t_s, g.force_n)
        run.verdict = weigher.result.verdict
        run.mass_kg = weigher.result.payload_mass_kg
        vehicle.close()
    finally:
        for task in tasks:
            task.cancel()
        conn.send(conn.mav.ug_sim_lockstep_encode(1, 1, 0, 0))
        await conn.aclose()
        await srv.aclose()
    return run


@pytest.fixture(scope="module", name="mav_run")
def fixture_mav_run() -> MavRun:
    return asyncio.run(asyncio.wait_for(_fly(time_constant_s=1.5), timeout=240.0))


@pytest.mark.slow
class TestForceLoopOverMavlink:
    def test_that_it_closes_at_steady_state_without_faults(self, mav_run: MavRun) -> None:
        assert not mav_run.faults, mav_run.faults
        assert mav_run.close_t_s - mav_run.contact_t_s <= 6.0
        assert math.isfinite(mav_run.closed_t_s)

    def test_that_force_tracks_and_contact_holds_through_jamming(self, mav_run: MavRun) -> None:
        jam = [f for t, f in mav_run.forces_n if t >= mav_run.close_t_s]
        settled = [f for t, f in mav_run.forces_n if mav_run.contact_t_s + 1.5 <= t]
        assert jam and min(jam) >= 0.5
        assert math.sqrt(sum((f - 2.0) ** 2 for f in jam) / len(jam)) <= 0.3
        assert max(settled) <= 5.0

    def test_that_the_payload_is_held_and_weighed(self, mav_run: MavRun) -> None:
        assert mav_run.attached
        assert mav_run.verdict is GraspVerdict.HELD
        assert mav_run.mass_kg == pytest.approx(0.2, abs=0.03)
