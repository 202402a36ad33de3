"""The UG model (hil_sim/physics/gripper.py) against the paper's formulas (1)-(3) and the grasp rules."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from hil_sim.physics.gripper import GraspLogic, GripperState, UgGripper, UgParams, classify_beta


def _jam(g: UgGripper, duration_s: float, dt_s: float = 0.01) -> None:
    for _ in range(round(duration_s / dt_s)):
        g.step(dt_s)


class TestUgForceLaw:
    @pytest.mark.parametrize("d_m", [0.030, 0.060])
    @pytest.mark.parametrize("x_m", [0.002, 0.0125, 0.0201, 0.035])
    def test_that_open_force_is_the_air_spring_fit_for_a_known_diameter(self, d_m: float, x_m: float) -> None:
        p = UgParams(payload_diameter_m=d_m)
        g = UgGripper(p)
        expected = p.a1 * (d_m * 1000.0) * x_m**p.a2   # x below x_a^u: F_imp not engaged, eq. (1)
        assert g.force_n(x_m) == pytest.approx(expected, rel=1e-12)

    def test_that_force_doubles_with_diameter_and_is_zero_without_contact(self) -> None:
        g30, g60 = UgGripper(UgParams(payload_diameter_m=0.03)), UgGripper(UgParams(payload_diameter_m=0.06))
        assert g60.force_n(0.015) == pytest.approx(2.0 * g30.force_n(0.015))
        assert g30.force_n(0.0) == 0.0 and g30.force_n(-0.01) == 0.0

    def test_that_two_newton_needs_about_twenty_mm_when_open(self) -> None:
        g = UgGripper()
        assert g.force_n(0.0195) < 2.0 < g.force_n(0.0207)

    def test_that_rigid_part_adds_f_imp_beyond_the_jammed_free_length(self) -> None:
        p = UgParams()
        g = UgGripper(p)
        x = p.x_a_u_m + 0.003
        expected = p.a1 * 30.0 * x**p.a2 + p.a3 * 0.003**p.a4
        assert g.force_n(x) == pytest.approx(expected, rel=1e-9)

    def test_that_force_at_fixed_depth_never_rises_while_jamming(self) -> None:
        g = UgGripper()
        g.command(True)
        for x in (0.010, 0.0201, 0.030, 0.045):
            g2 = UgGripper()
            g2.command(True)
            prev = g2.force_n(x)
            for _ in range(2000):
                g2.step(0.01)
                f = g2.force_n(x)
                assert f <= prev + 1e-12
                prev = f
        # and at 2 N's depth contact is lost once the membrane has shrunk: the vehicle must descend
        _jam(g, 10.0)
        assert g.force_n(0.0201) == 0.0
        assert not g.in_contact(0.0201)

    def test_that_jammed_membrane_is_much_stiffer_at_two_newton(self) -> None:
        g = UgGripper()
        k_open = g.stiffness_n_m(0.0201)
        g.command(True)
        _jam(g, 30.0)
        x = g.params.x_a_u_m  # find the depth of 2 N by bisection
        lo, hi = 0.0, 0.06
        for _ in range(60):
            x = 0.5 * (lo + hi)
            lo, hi = (x, hi) if g.force_n(x) < 2.0 else (lo, x)
        assert g.force_n(x) == pytest.approx(2.0, abs=1e-6)
        assert g.stiffness_n_m(x) > 15.0 * k_open

    def test_that_stiffness_is_the_derivative_of_force(self) -> None:
        g = UgGripper()
        g.command(True)
        _jam(g, 3.0)
        for x in (0.03, 0.045, 0.05):
            dx = 1e-7
            numeric = (g.force_n(x + dx) - g.force_n(x - dx)) / (2 * dx)
            assert g.stiffness_n_m(x) == pytest.approx(numeric, rel=1e-4)


class TestUgBeta:
    def test_that_beta_covers_63_percent_of_its_travel_at_t(self) -> None:
        p = UgParams()
        g = UgGripper(p)
        g.command(True)
        _jam(g, p.time_constant_s, dt_s=0.001)
        assert 1.0 - g.beta == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)

    def test_that_discretisation_is_exact_for_any_step(self) -> None:
        a, b = UgGripper(), UgGripper()
        a.command(True)
        b.command(True)
        a.step(2.0)
        _jam(b, 2.0, dt_s=0.002)
        assert a.beta == pytest.approx(b.beta, rel=1e-9)

    def test_that_state_follows_eq3_thresholds(self) -> None:
        p = UgParams()
        assert classify_beta(1.0, p) is GripperState.OPEN
        assert classify_beta(0.99, p) is GripperState.OPEN
        assert classify_beta(0.5, p) is GripperState.TRANSITION
        assert classify_beta(0.01, p) is GripperState.CLOSED
        assert int(GripperState.CLOSED) == 2 and int(GripperState.TRANSITION) == 1

    def test_that_closed_is_reached_after_about_4_6_time_constants_and_opening_returns(self) -> None:
        p = UgParams()
        g = UgGripper(p)
        g.command(True)
        _jam(g, 4.5 * p.time_constant_s)
        assert g.state is GripperState.TRANSITION
        _jam(g, 0.2 * p.time_constant_s)
        assert g.state is GripperState.CLOSED
        assert g.extension_m == pytest.approx(p.travel_m - p.x_a_u_m, abs=1e-3)
        g.command(False)
        _jam(g, 5.0 * p.time_constant_s)
        assert g.state is GripperState.OPEN

    def test_that_bad_params_and_steps_are_rejected_with_names(self) -> None:
        with pytest.raises(ValidationError, match="closed_threshold"):
            UgParams(closed_threshold=0.9, open_threshold=0.1)
        with pytest.raises(ValidationError):
            UgParams(unknown=1.0)  # type: ignore[call-arg]
        with pytest.raises(ValueError, match="dt_s"):
            UgGripper().step(-0.1)
        with pytest.raises(ValueError, match="x_m"):
            UgGripper().force_n(float("nan"))


def _grasp_run(contact_until_s: float | None = None, force_n: float = 2.0,
               params: UgParams | None = None) -> tuple[UgGripper, GraspLogic, float]:
    """Close at t = 0 and jam with a constant activation force; contact optionally ends early."""
    p = params or UgParams()
    g, logic = UgGripper(p), GraspLogic(p)
    g.command(True)
    dt, t = 0.01, 0.0
    while g.state is not GripperState.CLOSED:
        in_contact = contact_until_s is None or t < contact_until_s
        logic.update(t, in_contact, force_n if in_contact else 0.0, g.state, g.close_commanded)
        g.step(dt)
        t += dt
    logic.update(t, contact_until_s is None, force_n, g.state, g.close_commanded)
    return g, logic, t


class TestGraspLogic:
    def test_that_it_attaches_only_when_jammed_in_contact(self) -> None:
        _, logic, _ = _grasp_run()
        assert logic.attached
        assert logic.holding_force_n == pytest.approx(6.0 * 2.0)
        assert logic.holding_force_for(2.5) == pytest.approx(15.0)

    def test_that_it_does_not_attach_before_closed(self) -> None:
        p = UgParams()
        g, logic = UgGripper(p), GraspLogic(p)
        g.command(True)
        for i in range(1000):
            assert not logic.update(i * 0.01, True, 2.0, g.state, True)
            g.step(0.01)
        assert g.state is GripperState.TRANSITION

    def test_that_contact_lost_during_transition_fails_the_grasp(self) -> None:
        _, logic, _ = _grasp_run(contact_until_s=3.0)
        assert not logic.attached
        assert logic.failed_reason is not None and "contact lost" in logic.failed_reason

    def test_that_a_one_step_contact_flicker_is_not_a_lost_contact(self) -> None:
        p = UgParams()
        g, logic = UgGripper(p), GraspLogic(p)
        g.command(True)
        t = 0.0
        while g.state is not GripperState.CLOSED:
            flicker = abs(t - 5.0) < 0.004
            logic.update(t, not flicker, 2.0, g.state, True)
            g.step(0.002)
            t += 0.002
        assert logic.update(t, True, 2.0, g.state, True)

    def test_that_weak_activation_force_fails(self) -> None:
        _, logic, _ = _grasp_run(force_n=0.2)
        assert not logic.attached and "activation force" in (logic.failed_reason or "")

    def test_that_pull_beyond_holding_force_drops_and_payload_weight_does_not(self) -> None:
        g, logic, t = _grasp_run(force_n=2.0)
        assert logic.update(t + 0.01, False, -0.2 * 9.80665, g.state, True)   # lifted: weight hangs
        assert not logic.update(t + 0.02, False, -(logic.holding_force_n + 0.1), g.state, True)
        assert logic.last_event is not None and logic.last_event.startswith("dropped")

    def test_that_opening_releases_and_allows_a_new_attempt(self) -> None:
        g, logic, t = _grasp_run()
        g.command(False)
        assert not logic.update(t + 0.01, True, 2.0, g.state, g.close_commanded)
        assert logic.last_event == "released"
        while g.state is not GripperState.OPEN:
            g.step(0.05)
            t += 0.05
            logic.update(t, True, 2.0, g.state, g.close_commanded)
        g.command(True)
        while g.state is not GripperState.CLOSED:
            logic.update(t, True, 2.0, g.state, True)
            g.step(0.05)
            t += 0.05
        assert logic.update(t, True, 2.0, g.state, True)
