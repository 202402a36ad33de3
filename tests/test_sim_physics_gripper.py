"""The jamming gripper inside the physics: contact force law, jamming, attach, weigh, drop, release."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_sim.config.sim import GripperMountConfig, PayloadConfig, SimConfig
from hil_sim.physics.gripper import GripperState, UgGripper, UgParams
from hil_sim.physics.membrane import equilibrium_penetration
from hil_sim.px4.flight_stack import AttitudeSetpoint, TrajectorySetpoint
from hil_sim.px4.vehicle import Px4Simulation, px4_simulation

NAN = float("nan")
LEVEL = (1.0, 0.0, 0.0, 0.0)
D_M = 0.06  # a known payload diameter for the force law


def make_sim(payload_mass_kg: float = 0.2, **ug: float) -> Px4Simulation:
    cfg = SimConfig(
        payload=PayloadConfig(mass_kg=payload_mass_kg, diameter_m=D_M),
        gripper=UgParams(payload_diameter_m=D_M, **ug),
    )
    return px4_simulation(cfg, seed=2, egl=False)


def thrust_for_contact(sim: Px4Simulation, force_n: float) -> float:
    """Normalised thrust that leaves ``force_n`` of the weight on the membrane (hover-thrust scaling)."""
    weight_n = sim.config.vehicle.mass_kg * sim.config.physics.gravity_m_s2
    return sim.flight.hover_thrust * (1.0 - force_n / weight_n)


def press_on_payload(sim: Px4Simulation, force_n: float) -> None:
    """Take off, fly over the payload, descend until first touch, then press with ``force_n``."""
    px, py, _ = sim.payload_pose()[0]
    sim.flight.arm()
    sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, 0.0, 0.8), 0.0))
    sim.step_for(2.0)
    sim.flight.set_setpoint(TrajectorySetpoint.position((px, py, 0.8), 0.0))
    sim.step_for(7.0)
    sim.flight.set_setpoint(TrajectorySetpoint(position_m=(px, py, NAN), velocity_m_s=(0.0, 0.0, -0.3), yaw_rad=0.0))
    while sim.contact_force_n <= 0.0:
        assert sim.t_s < 30.0, "never touched the payload"
        sim.step()
    sim.flight.set_setpoint(AttitudeSetpoint(LEVEL, thrust_for_contact(sim, force_n)))
    sim.step_for(2.0)


def mean_over(sim: Px4Simulation, duration_s: float, fn: object) -> float:
    vals = []
    for _ in range(round(duration_s / sim.dt_s)):
        sim.step()
        vals.append(fn())  # type: ignore[operator]
    return float(np.mean(vals))


class TestEquilibriumPenetration:
    def test_that_the_open_membrane_carries_the_load_at_the_equilibrium(self) -> None:
        g = UgGripper(UgParams(payload_diameter_m=D_M))
        travel = g.params.travel_m
        for load_n in (1.0, 5.0, 13.0):
            x = equilibrium_penetration(g, travel, load_n)
            assert 0.0 < x < travel
            assert g.force_n(x) == pytest.approx(load_n, rel=1e-6)

    def test_that_a_load_beyond_the_full_travel_stops_at_the_hard_stop(self) -> None:
        g = UgGripper(UgParams(payload_diameter_m=D_M))
        travel = g.params.travel_m
        assert equilibrium_penetration(g, travel, g.force_n(travel) + 1.0) == travel

    def test_that_the_vehicle_starts_at_rest_on_its_membrane(self) -> None:
        with make_sim() as sim:
            weight_n = sim.config.vehicle.mass_kg * sim.config.physics.gravity_m_s2
            sim.step()
            assert sim.contact_force_n == pytest.approx(weight_n, rel=0.02)
            assert sim.on_ground


class TestGripperInPhysics:
    @pytest.mark.parametrize(("stiffness_n_m", "holds"), [(300.0, True), (0.0, False)])
    def test_that_the_membrane_holds_a_sideways_push_below_the_friction_limit(
            self, stiffness_n_m: float, holds: bool) -> None:
        # Pressed on the ground with 3 N, tilted 1.5 deg: ~0.5 N sideways, far below mu F_n. A membrane
        # sticks (stiction); viscous friction alone (stiffness 0) lets it creep at 0.5 N / 30 N s/m.
        cfg = SimConfig(payload=PayloadConfig(enabled=False),
                        gripper_mount=GripperMountConfig(lateral_stiffness_n_m=stiffness_n_m))
        with px4_simulation(cfg, seed=2, egl=False) as sim:
            sim.flight.arm()
            sim.flight.set_setpoint(AttitudeSetpoint(LEVEL, thrust_for_contact(sim, 3.0)))
            sim.step_for(2.0)
            x0 = sim.truth().position_m
            roll = math.radians(1.5)
            tilted = (math.cos(roll / 2.0), math.sin(roll / 2.0), 0.0, 0.0)
            sim.flight.set_setpoint(AttitudeSetpoint(tilted, thrust_for_contact(sim, 3.0)))
            sim.step_for(3.0)
            moved = math.dist(sim.truth().position_m[:2], x0[:2])
            assert sim.contact_force_n > 1.0  # still pressing
        if holds:
            assert moved < 0.01, f"crept {moved:.3f} m"
        else:
            assert moved > 0.03, f"moved only {moved:.3f} m"

    def test_that_contact_force_follows_the_model_and_the_force_balance(self) -> None:
        with make_sim() as sim:
            press_on_payload(sim, 1.0)
            for target_n in (1.0, 2.5, 4.0):
                sim.flight.set_setpoint(AttitudeSetpoint(LEVEL, thrust_for_contact(sim, target_n)))
                sim.step_for(1.5)
                f = mean_over(sim, 0.5, lambda: sim.contact_force_n)
                x = sim.penetration_m
                # Geometry: x is the open membrane's lowest point below the payload's top face.
                top_z = sim.payload_pose()[0][2] + sim.config.payload.height_m / 2.0
                assert x == pytest.approx(top_z - sim.truth().membrane_bottom_m[2], abs=1e-3)
                assert f == pytest.approx(sim.gripper.force_n(x), rel=0.02, abs=0.02)
                assert f == pytest.approx(target_n, rel=0.05)
                assert sim.load_cell_n() == pytest.approx(target_n, abs=0.15)
            assert sim.gripper.state == GripperState.OPEN and not sim.payload_attached

    def test_that_the_first_payload_contact_speed_is_recorded(self) -> None:
        with make_sim() as sim:
            assert sim.first_payload_contact_speed_m_s is None
            press_on_payload(sim, 1.0)
            assert sim.first_payload_contact_speed_m_s == pytest.approx(0.3, abs=0.06)

    def test_that_closing_away_from_the_payload_attaches_nothing(self) -> None:
        with make_sim(time_constant_s=1.0) as sim:
            sim.flight.arm()
            sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, -2.5, 0.6), 0.0))
            sim.step_for(6.0)
            sim.gripper_command(True)
            sim.step_for(6.0)
            assert sim.gripper.state == GripperState.CLOSED
            assert not sim.payload_attached

    def test_that_losing_contact_during_the_transition_fails_the_grasp(self) -> None:
        with make_sim() as sim:
            press_on_payload(sim, 2.5)
            sim.gripper_command(True)
            sim.step_for(3.0)
            assert sim.gripper.state == GripperState.TRANSITION
            px, py, _ = sim.payload_pose()[0]
            sim.flight.set_setpoint(TrajectorySetpoint.position((px, py, 0.8), 0.0))
            sim.step_for(25.0)
            assert sim.gripper.state == GripperState.CLOSED
            assert not sim.payload_attached
            assert sim.payload_pose()[0][2] == pytest.approx(sim.config.payload.height_m / 2.0, abs=0.005)

    def test_that_a_too_heavy_payload_drops_on_lift(self) -> None:
        # 0.6 N activation -> 3.6 N holding force, less than the 0.5 kg payload's 4.9 N weight.
        with make_sim(payload_mass_kg=0.5, time_constant_s=1.0) as sim:
            press_on_payload(sim, 0.6)
            sim.gripper_command(True)
            sim.step_for(6.0)
            assert sim.payload_attached
            px, py, _ = sim.payload_pose()[0]
            sim.flight.set_setpoint(TrajectorySetpoint.position((px, py, 1.0), 0.0))
            sim.step_for(4.0)
            assert not sim.payload_attached
            assert sim.grasp_event is not None and sim.grasp_event.startswith("dropped")
            assert sim.payload_pose()[0][2] < 0.1


@pytest.fixture(name="grasp_run", scope="module")
def fixture_grasp_run() -> dict[str, object]:
    """One full grasp with the paper's parameters (T = 4.3 s, 1 %/99 %): press 2.5 N, jam, lift, open."""
    rec: dict[str, object] = {}
    sim = make_sim()
    press_on_payload(sim, 2.5)
    z_before = sim.truth().position_m[2]
    t_close = sim.t_s
    sim.gripper_command(True)
    attached_in_transition = False
    beta_at_t: float | None = None
    while sim.gripper.state != GripperState.CLOSED:
        sim.step()
        if beta_at_t is None and sim.t_s - t_close >= sim.config.gripper.time_constant_s:
            beta_at_t = sim.gripper.beta
        if sim.gripper.state != GripperState.CLOSED:
            attached_in_transition |= sim.payload_attached
        assert sim.t_s - t_close < 40.0
    sim.step_for(0.1)
    rec["beta_at_T"] = beta_at_t
    rec["attached_in_transition"] = attached_in_transition
    rec["attached_when_closed"] = sim.payload_attached
    rec["descent_while_jamming_m"] = z_before - sim.truth().position_m[2]
    px, py, _ = sim.payload_pose()[0]
    sim.flight.set_setpoint(TrajectorySetpoint.position((px, py, 1.2), 0.0))
    sim.step_for(8.0)
    rec["load_cell_lifted_n"] = mean_over(sim, 1.0, sim.load_cell_n)
    rec["payload_z_lifted_m"] = sim.payload_pose()[0][2]
    rec["attached_lifted"] = sim.payload_attached
    sim.gripper_command(False)
    sim.step_for(0.05)
    rec["attached_after_open"] = sim.payload_attached
    sim.step_for(2.0)
    rec["payload_z_after_open_m"] = sim.payload_pose()[0][2]
    rec["load_cell_after_open_n"] = mean_over(sim, 0.5, sim.load_cell_n)
    rec["payload_height_m"] = sim.config.payload.height_m
    sim.close()
    return rec


@pytest.mark.slow
class TestFullGrasp:
    def test_that_beta_reaches_63_percent_of_its_travel_at_T(self, grasp_run: dict[str, object]) -> None:
        assert grasp_run["beta_at_T"] == pytest.approx(math.exp(-1.0), abs=0.01)

    def test_that_the_payload_is_attached_only_once_jammed(self, grasp_run: dict[str, object]) -> None:
        assert grasp_run["attached_in_transition"] is False
        assert grasp_run["attached_when_closed"] is True

    def test_that_the_vehicle_descends_as_the_membrane_shrinks(self, grasp_run: dict[str, object]) -> None:
        assert grasp_run["descent_while_jamming_m"] > 0.015  # x_a^u = 40.8 mm of shrinkage, partly absorbed

    def test_that_a_lifted_200_g_payload_reads_its_weight(self, grasp_run: dict[str, object]) -> None:
        assert grasp_run["attached_lifted"] is True
        assert grasp_run["payload_z_lifted_m"] > 0.8
        assert grasp_run["load_cell_lifted_n"] == pytest.approx(-0.2 * 9.81, abs=0.1)

    def test_that_opening_releases_the_payload(self, grasp_run: dict[str, object]) -> None:
        assert grasp_run["attached_after_open"] is False
        assert grasp_run["payload_z_after_open_m"] < float(grasp_run["payload_height_m"])  # type: ignore[arg-type]
        assert abs(float(grasp_run["load_cell_after_open_n"])) < 0.1  # type: ignore[arg-type]
