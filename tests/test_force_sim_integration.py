"""Force control closed over hil_sim's pybullet physics (in-process, no MAVLink): the whole grasp.

Approach -> contact (Remark 2) -> 2 N tracking -> CLOSE at steady state -> jamming -> CLOSED and
attached -> lift with the off-contact hold -> weigh (0.2 kg) -> mass feed-forward. The attitude +
normalised thrust setpoint is what SET_ATTITUDE_TARGET carries; the flight stack tracks it as PX4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest

from aerocommon.frames import quat_from_yaw
from gcs.force import (
    ForceControlConfig,
    ForceController,
    ForcePhase,
    GraspVerdict,
    PayloadWeigher,
    ThrustMapConfig,
    WeighResult,
)
from hil_sim.config.sim import PayloadConfig, SimConfig
from hil_sim.physics.gripper import UgParams
from hil_sim.px4.flight_stack import AttitudeSetpoint, TrajectorySetpoint
from hil_sim.px4.vehicle import px4_simulation

NAN = float("nan")


@dataclass
class GraspRecord:
    contact_t_s: float = math.nan          # after entering force mode
    close_t_s: float = math.nan
    settle_after_contact_s: float = math.inf
    attached: bool = False
    attached_lifted: bool = False
    jam_forces: list[float] = field(default_factory=list)
    after_transient_forces: list[float] = field(default_factory=list)
    weigh: WeighResult | None = None
    hold_error_m: float = math.nan
    payload_lifted_z_m: float = math.nan


@pytest.fixture(scope="module", name="grasp", params=[1.0, 4.3], ids=["T=1.0s", "T=4.3s(paper)"])
def fixture_grasp(request: pytest.FixtureRequest) -> GraspRecord:
    return run_grasp(float(request.param))


def run_grasp(time_constant_s: float) -> GraspRecord:
    """Fly the whole grasp with the UG's beta time constant ``time_constant_s``."""
    rec = GraspRecord()
    cfg = SimConfig(payload=PayloadConfig(mass_kg=0.2), gripper=UgParams(time_constant_s=time_constant_s))
    with px4_simulation(cfg, seed=4) as sim:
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
                rec.close_t_s = sim.t_s - t_enter
            sim.flight.set_setpoint(AttitudeSetpoint(q_level, cmd.thrust_norm))       # type: ignore[arg-type]
            log.append((sim.t_s, sim.contact_force_n, cmd.phase))
            if cmd.contact and math.isnan(rec.contact_t_s):
                rec.contact_t_s = sim.t_s - t_enter
            sim.step_for(0.01)
            if cmd.closed:
                break
            assert sim.t_s - t_enter < 10.0 + 5.0 * time_constant_s, f"no CLOSED (phase {cmd.phase})"
        sim.step_for(0.05)
        rec.attached = sim.payload_attached
        t_close, t_contact = t_enter + rec.close_t_s, t_enter + rec.contact_t_s
        rec.jam_forces = [f for t, f, _ in log if t >= t_close]
        settle: float | None = None        # first time from which |f - 2| <= 0.1 N until CLOSE
        for t, f, _ in log:
            if t >= t_close:
                break
            settle = (t if settle is None else settle) if abs(f - 2.0) <= 0.1 else None
        rec.settle_after_contact_s = math.inf if settle is None else settle - t_contact
        rec.after_transient_forces = [f for t, f, _ in log if t >= t_contact + 1.5]
        # lift with the off-contact hold, weigh, then feed the mass forward
        weigher = PayloadWeigher(ctl.config.grasp_min_weight_n, ctl.config.weigh_time_s)
        z0, t0 = sim.truth().position_m[2], sim.t_s
        weigher.start(t0)
        errs_after: list[float] = []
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
        rec.weigh = weigher.result
        rec.attached_lifted = sim.payload_attached
        rec.hold_error_m = sum(errs_after) / len(errs_after)
        rec.payload_lifted_z_m = float(sim.payload_pose()[0][2])
    return rec


@pytest.mark.slow
class TestForceControlInPhysics:
    def test_that_contact_is_detected_and_the_gripper_closes_at_steady_state(self, grasp: GraspRecord) -> None:
        assert grasp.close_t_s - grasp.contact_t_s <= 6.0

    def test_that_the_force_is_held_near_nominal_and_contact_is_kept(self, grasp: GraspRecord) -> None:
        assert grasp.settle_after_contact_s <= 4.0
        jam = grasp.jam_forces
        assert jam and min(jam) >= 0.5
        assert math.sqrt(sum((f - 2.0) ** 2 for f in jam) / len(jam)) <= 0.3
        assert max(grasp.after_transient_forces) <= 5.0

    def test_that_the_payload_is_attached_lifted_and_weighed(self, grasp: GraspRecord) -> None:
        assert grasp.attached and grasp.attached_lifted
        assert grasp.weigh is not None and grasp.weigh.verdict is GraspVerdict.HELD
        assert grasp.weigh.payload_mass_kg == pytest.approx(0.2, abs=0.02)
        assert grasp.payload_lifted_z_m > 0.3
        assert grasp.hold_error_m < 0.02
