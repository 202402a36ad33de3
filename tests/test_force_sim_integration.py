"""Force control closed over hil_sim's pybullet physics (in-process, no MAVLink): the whole grasp.

Approach -> contact (Remark 2) -> 2 N tracking -> CLOSE at steady state -> jamming -> CLOSED and
attached -> lift with the off-contact hold -> weigh (0.2 kg) -> mass feed-forward. The attitude +
normalised thrust setpoint is what SET_ATTITUDE_TARGET carries; the flight stack tracks it as PX4.
"""

from __future__ import annotations

import math

import pytest

from gcs.force import (
    ForceControlConfig,
    ForceController,
    ForcePhase,
    GraspVerdict,
    PayloadWeigher,
    ThrustMapConfig,
)
from gcs.frames import quat_from_yaw
from hil_sim.config import PayloadConfig, SimConfig
from hil_sim.flight_stack import AttitudeSetpoint, TrajectorySetpoint
from hil_sim.gripper import UgParams
from hil_sim.simulation import Simulation

NAN = float("nan")


@pytest.fixture(scope="module", name="grasp")
def fixture_grasp() -> dict[str, object]:
    return run_grasp()


def run_grasp() -> dict[str, object]:
    """Fly the whole grasp; returns what the tests check."""
    rec: dict[str, object] = {}
    cfg = SimConfig(payload=PayloadConfig(mass_kg=0.2), gripper=UgParams(time_constant_s=1.0))
    with Simulation(cfg, seed=4) as sim:
        px, py, _ = sim.payload_pose()[0]
        top_z = sim.payload_pose()[0][2] + sim.config.payload.height_m / 2.0
        sim.flight.arm()
        sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, 0.0, 0.8), 0.0))
        sim.step_for(2.0)
        sim.flight.set_setpoint(TrajectorySetpoint.position((px, py, 0.8), 0.0))
        sim.step_for(7.0)
        sim.flight.set_setpoint(TrajectorySetpoint(position_m=(px, py, NAN), velocity_m_s=(0.0, 0.0, -0.1),
                                                   yaw_rad=0.0))
        while sim.truth().membrane_bottom_m[2] > top_z + 0.02:       # hand over 2 cm above the payload
            sim.step()
            assert sim.t_s < 30.0
        truth = sim.truth()
        q_level = tuple(float(c) for c in quat_from_yaw(0.0))
        mass = sim.config.vehicle.mass_kg
        ctl = ForceController(ForceControlConfig(empty_mass_kg=mass),
                              ThrustMapConfig(empty_mass_kg=mass, hover_thrust=sim.flight.hover_thrust))
        ctl.reset(sim.t_s)
        log: list[tuple[float, float, ForcePhase]] = []
        last_sample = -1.0
        t_enter = sim.t_s
        while True:
            truth = sim.truth()
            fresh = sim.load_cell_sample_t_s != last_sample
            last_sample = sim.load_cell_sample_t_s
            cmd = ctl.step(sim.t_s, sim.load_cell_n() if fresh else None, truth.position_m[2],
                           truth.velocity_m_s[2], beta=sim.gripper.beta, gripper_state=int(sim.gripper.state),
                           f_m_t_s=last_sample)
            assert cmd.fault is None, cmd.fault
            if cmd.close_gripper and not sim.gripper.close_commanded:
                sim.gripper_command(True)
                rec["close_t_s"] = sim.t_s - t_enter
            sim.flight.set_setpoint(AttitudeSetpoint(q_level, cmd.thrust_norm))       # type: ignore[arg-type]
            log.append((sim.t_s, sim.contact_force_n, cmd.phase))
            if cmd.contact and "contact_t_s" not in rec:
                rec["contact_t_s"] = sim.t_s - t_enter
            sim.step_for(0.01)
            if cmd.closed:
                break
            assert sim.t_s - t_enter < 20.0, f"no CLOSED (phase {cmd.phase})"
        sim.step_for(0.05)
        rec["attached"] = sim.payload_attached
        t_close = t_enter + float(rec["close_t_s"])  # type: ignore[arg-type]
        t_contact = t_enter + float(rec["contact_t_s"])  # type: ignore[arg-type]
        rec["jam_forces"] = [f for t, f, _ in log if t >= t_close]
        settle = None                      # first time from which |f - 2| <= 0.1 N until CLOSE
        for t, f, _ in log:
            if t >= t_close:
                break
            settle = (t if settle is None else settle) if abs(f - 2.0) <= 0.1 else None
        rec["settle_after_contact_s"] = math.inf if settle is None else settle - t_contact
        rec["after_transient_forces"] = [f for t, f, _ in log if t >= t_contact + 1.5]
        # lift with the off-contact hold, weigh, then feed the mass forward
        weigher = PayloadWeigher(ctl.config.grasp_min_weight_n, ctl.config.weigh_time_s)
        z0, t0 = sim.truth().position_m[2], sim.t_s
        weigher.start(t0)
        errs_after = []
        while sim.t_s - t0 < 8.0:
            truth = sim.truth()
            z_ref = z0 + min(0.2 * (sim.t_s - t0), 0.4)
            res = weigher.update(sim.t_s, sim.load_cell_n())
            if res.verdict is GraspVerdict.HELD and ctl.mass.payload_mass_kg == 0.0:
                ctl.mass.set_payload(res.payload_mass_kg)
            cmd = ctl.hold(sim.t_s, z_ref, truth.position_m[2], truth.velocity_m_s[2],
                           0.2 if z_ref < z0 + 0.4 else 0.0)
            sim.flight.set_setpoint(AttitudeSetpoint(q_level, cmd.thrust_norm))       # type: ignore[arg-type]
            sim.step_for(0.01)
            if sim.t_s - t0 > 6.0:
                errs_after.append(abs(sim.truth().position_m[2] - z_ref))
        rec["weigh"] = weigher.result
        rec["attached_lifted"] = sim.payload_attached
        rec["hold_error_m"] = sum(errs_after) / len(errs_after)
        rec["payload_lifted_z_m"] = sim.payload_pose()[0][2]
        rec["payload_height_m"] = sim.config.payload.height_m
    return rec


@pytest.mark.slow
class TestForceControlInPhysics:
    def test_that_contact_is_detected_and_the_gripper_closes_at_steady_state(self, grasp: dict[str, object]) -> None:
        assert float(grasp["close_t_s"]) - float(grasp["contact_t_s"]) <= 6.0  # type: ignore[arg-type]

    def test_that_the_force_is_held_near_nominal_and_contact_is_kept(self, grasp: dict[str, object]) -> None:
        assert float(grasp["settle_after_contact_s"]) <= 4.0  # type: ignore[arg-type]
        jam = grasp["jam_forces"]
        assert min(jam) >= 0.5  # type: ignore[type-var]
        rms = math.sqrt(sum((f - 2.0) ** 2 for f in jam) / len(jam))  # type: ignore[attr-defined,arg-type]
        assert rms <= 0.3
        assert max(grasp["after_transient_forces"]) <= 5.0  # type: ignore[type-var]

    def test_that_the_payload_is_attached_lifted_and_weighed(self, grasp: dict[str, object]) -> None:
        assert grasp["attached"] is True and grasp["attached_lifted"] is True
        weigh = grasp["weigh"]
        assert weigh.verdict is GraspVerdict.HELD  # type: ignore[attr-defined]
        assert weigh.payload_mass_kg == pytest.approx(0.2, abs=0.02)  # type: ignore[attr-defined]
        assert float(grasp["payload_lifted_z_m"]) > 0.3  # type: ignore[arg-type]
        assert float(grasp["hold_error_m"]) < 0.02  # type: ignore[arg-type]
