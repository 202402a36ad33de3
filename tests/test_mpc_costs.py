"""Cost terms of the OCP against values computed by hand from the paper's equations."""

from __future__ import annotations

import math

import casadi as cs
import numpy as np
import pytest

from gcs.mpc import MpcConfig, costs
from gcs.mpc.config import GraspWeights, PerceptionWeights, RepulsionWeights, TrackingWeights
from gcs.mpc.ocp import _GraspView, build_ocp, euler_step, rollout


def f(x) -> float:
    return float(cs.DM(x))


class TestLogistic:
    def test_that_sigmoid_is_half_gain_at_its_centre(self) -> None:
        assert f(costs.sigmoid(0.7, 0.7, 3.0, 5.0)) == pytest.approx(2.5)

    def test_that_sigmoid_equals_the_logistic_of_eq_10(self) -> None:
        for x in (-2.0, -0.3, 0.0, 0.4, 3.0):
            ref = 20.0 / (1.0 + math.exp(-1.5 * (x - 0.2)))
            assert f(costs.sigmoid(x, 0.2, 1.5, 20.0)) == pytest.approx(ref, rel=1e-12)

    def test_that_pulse_equals_eq_11_and_peaks_at_kg_at_zero(self) -> None:
        def sig(x: float, ks: float) -> float:
            return 1.0 / (1.0 + math.exp(-ks * x))

        for x in (-0.5, -0.01, 0.0, 0.02, 0.3):
            ref = 4.0 * 7.0 * sig(x, 30.0) * (1.0 - sig(x, 30.0))
            assert f(costs.pulse(x, 30.0, 7.0)) == pytest.approx(ref, rel=1e-9, abs=1e-15)
        assert f(costs.pulse(0.0, 30.0, 7.0)) == pytest.approx(7.0)

    def test_that_the_funnel_term_one_minus_pulse_is_zero_on_the_target(self) -> None:
        # The paper's "pulse = 0 at x = 0, no residual cost" is about c5 = 1 - pulse of (25).
        assert f(1.0 - costs.pulse(0.0, 176.2747, 1.0)) == pytest.approx(0.0, abs=1e-15)

    def test_that_pulse_gradient_stays_finite_far_from_zero(self) -> None:
        x = cs.SX.sym("x")
        g = cs.Function("g", [x], [cs.gradient(costs.pulse(x, 176.27, 1.0), x)])
        assert np.isfinite(float(g(50.0)))

    def test_that_ks_of_funnel_radius_0_1_m_is_176_27_from_eq_26(self) -> None:
        ks = GraspWeights(funnel_radius_m=0.1).k_s5
        assert ks == pytest.approx(176.2747, abs=1e-4)
        assert f(1.0 - costs.pulse(0.1**2, ks, 1.0)) == pytest.approx(0.5, abs=1e-12)


class TestPerception:
    cfg = MpcConfig()
    w = PerceptionWeights()

    def cost_at(self, p_c: tuple[float, float, float]) -> float:
        cam = self.cfg.camera
        return f(costs.perception_cost(cs.DM(p_c), 1.0, self.w, cam.half_tan_h, cam.half_tan_v))

    def test_that_the_image_point_is_the_projection_away_from_the_singularity(self) -> None:
        sx, sy = costs.image_point(cs.DM([0.4, -0.2, 2.0]), 80.0, 0.05)
        assert (f(sx), f(sy)) == pytest.approx((0.2, -0.1), rel=1e-12)

    def test_that_the_conditioned_depth_tends_to_kg_at_zero_depth(self) -> None:
        sx, _ = costs.image_point(cs.DM([0.01, 0.0, 0.0]), 80.0, 0.05)
        assert f(sx) == pytest.approx(0.01 / 0.05)

    def test_that_the_fov_cost_matches_eq_15_to_17_inside_the_view(self) -> None:
        p = (0.1, 0.05, 2.0)
        e = (0.05 / self.cfg.camera.half_tan_h) ** 2 + (0.025 / self.cfg.camera.half_tan_v) ** 2
        c_p1 = 5.0 / (1.0 + math.exp(-(e - 1.0)))
        c_pz = 1.0 / (1.0 + math.exp(30.0 * 2.0))
        c_p2 = 5.0 * c_pz + c_p1 * (1.0 - c_pz)
        pulse = 20.0 / math.cosh(0.5 * 0.1**2) ** 2
        ref = c_p2 * (1.0 + (0.1**2 + 0.05**2 + (c_pz * 2.0) ** 2) + c_pz * pulse)
        assert self.cost_at(p) == pytest.approx(ref, rel=1e-9)

    def test_that_the_fov_cost_is_small_inside_and_large_outside_and_behind(self) -> None:
        inside = self.cost_at((0.0, 0.0, 2.0))
        edge = self.cost_at((2.0 * self.cfg.camera.half_tan_h, 0.0, 2.0))
        outside = self.cost_at((4.0, 0.0, 1.0))
        behind = self.cost_at((0.0, 0.0, -2.0))
        assert inside < 1.5
        assert edge > 1.5 * inside
        assert outside > 10.0 * inside
        assert behind > 10.0 * inside

    def test_that_the_bias_term_makes_a_centred_target_behind_the_camera_cost_more(self) -> None:
        # (17)'s pulse pushes the optimizer to turn: dead-behind costs more than behind-to-the-side,
        # before the quadratic term takes over.
        dead_behind = self.cost_at((0.0, 0.0, -1.0))
        assert dead_behind > self.cost_at((1.0, 0.0, -1.0)) + 10.0
        no_bias = PerceptionWeights(k_g3=0.0)
        cam = self.cfg.camera
        flat = [f(costs.perception_cost(cs.DM([x, 0.0, -1.0]), 1.0, no_bias, cam.half_tan_h, cam.half_tan_v))
                for x in (0.0, 1.0)]
        assert flat[0] < flat[1]  # without the bias, turning away from dead-behind would cost more

    def test_that_lock_off_removes_the_perception_cost(self) -> None:
        cam = self.cfg.camera
        assert f(costs.perception_cost(cs.DM([3.0, 0, -1]), 0.0, self.w, cam.half_tan_h, cam.half_tan_v)) == 0.0

    def test_that_the_default_camera_sees_a_point_along_body_minus_y_pitched_30_deg(self) -> None:
        cam = self.cfg.camera
        # Vehicle at the origin, yaw 0, point 2 m along body -y and 2 tan(30 deg) below.
        d = 2.0
        p_vis = cs.DM([0.0, -d, -d * math.tan(math.radians(30.0))])
        p_c = costs.camera_point(cs.DM([0, 0, 0]), 0.0, p_vis, cam.rotation_body_cam(), np.zeros(3))
        assert np.allclose(np.array(p_c).ravel(), [0.0, 0.0, d / math.cos(math.radians(30.0))], atol=1e-12)


class TestTrackingGraspRepulsionEffort:
    def test_that_tracking_cost_matches_eq_23_by_hand(self) -> None:
        w = TrackingWeights()
        p, p_ref = cs.DM([1.0, 2.0, 1.0]), cs.DM([2.0, 2.0, 1.5])
        v = cs.DM([0.3, 0.4, 0.0, 0.2])
        val = f(costs.tracking_cost(p, 0.0, v, p_ref, math.pi, 0.2, 0.0, w))
        speed = math.sqrt(0.25 + 1e-6)
        ref = 10.0 * (1.0 + 0.25) + 20.0 * (speed - 0.2) ** 2 + 10.0 * 0.04 + 100.0 * 1.0
        assert val == pytest.approx(ref, rel=1e-12)
        with_lock = f(costs.tracking_cost(p, 0.0, v, p_ref, math.pi, 0.2, 1.0, w))
        assert with_lock == pytest.approx(ref - 100.0, rel=1e-12)

    def test_that_the_speed_profile_is_linear_over_the_horizon(self) -> None:
        assert costs.speed_reference(0, 26, 0.4, 0.0) == pytest.approx(0.4)
        assert costs.speed_reference(13, 26, 0.4, 0.0) == pytest.approx(0.2)
        assert costs.speed_reference(26, 26, 0.4, 0.1) == pytest.approx(0.1)

    def test_that_grasp_cost_is_half_the_altitude_weight_at_z_safe_away_from_the_target(self) -> None:
        g = _GraspView(MpcConfig())
        val = f(costs.grasp_cost(cs.DM([2.0, 0, 0.5]), cs.DM.zeros(4), cs.DM([0, 0, 0]), 0.5, g))
        assert val == pytest.approx(50.0 * 0.5, rel=1e-9)  # c4 = 1/2, c5 = 1

    def test_that_grasp_cost_only_penalises_speed_right_above_the_target(self) -> None:
        g = _GraspView(MpcConfig())
        v = cs.DM([0.1, 0.0, -0.2, 0.5])
        val = f(costs.grasp_cost(cs.DM([0.0, 0.0, 0.1]), v, cs.DM([0, 0, 0]), 0.5, g))
        assert val == pytest.approx(80.0 * (0.01 + 0.04), rel=1e-9)  # c5 = 0: altitude term off

    def test_that_grasp_cost_vanishes_high_above_z_safe(self) -> None:
        g = _GraspView(MpcConfig())
        assert f(costs.grasp_cost(cs.DM([3.0, 0, 2.0]), cs.DM.zeros(4), cs.DM([0, 0, 0]), 0.5, g)) < 1e-10

    def test_that_repulsion_matches_the_reading_of_eq_29_30_by_hand(self) -> None:
        w = RepulsionWeights(form="paper")
        obs = [(0.0, 2.0, 2.0, 1.0)]
        centre = f(costs.repulsion_cost(0.0, 2.0, obs, w))
        c_r = 20.0 / (1.0 + math.exp(-1.0))
        gate = 1.0 / (1.0 + math.exp(-20.0))
        assert centre == pytest.approx(c_r * (1.0 + gate), rel=1e-9)
        on_boundary = f(costs.repulsion_cost(1.0, 2.0, obs, w))
        assert on_boundary == pytest.approx(10.0, rel=1e-9)
        assert f(costs.repulsion_cost(10.0, 2.0, obs, w)) < 1e-30

    def test_that_effort_is_the_weighted_square(self) -> None:
        assert f(costs.effort_cost(cs.DM([1.0, -2.0, 0.5, 0.1]), (10, 10, 10, 10))) == pytest.approx(
            10 * (1 + 4 + 0.25 + 0.01)
        )


class TestModel:
    def test_that_the_euler_step_rotates_body_velocity_by_yaw(self) -> None:
        cfg = MpcConfig()
        x = cs.DM([1.0, 2.0, 3.0, math.pi / 2, 0.5, 0.0, -0.1, 0.2])
        u = cs.DM([1.0, 0.0, 0.0, 0.0])
        nxt = np.array(euler_step(x, u, cfg)).ravel()
        ref = [1.0, 2.0 + 0.05, 3.0 - 0.01, math.pi / 2 + 0.02,
               0.5 + 0.1 * (1.0 - 0.5) / 0.51, 0.0, -0.1 + 0.1 * 0.1 / 0.40, 0.2 - 0.1 * 0.2 / 0.54]
        assert nxt == pytest.approx(ref, abs=1e-12)

    def test_that_the_float_rollout_matches_the_casadi_model(self) -> None:
        cfg = MpcConfig()
        ocp = build_ocp(cfg)
        rng = np.random.default_rng(1)
        x0, u = rng.normal(size=8), rng.uniform(-1.0, 1.0, size=(26, 4))
        ref = np.array(ocp.rollout_fn(u.ravel(), np.r_[x0, np.zeros(cfg.n_params - 8)])).T
        assert np.abs(rollout(x0, u, cfg) - ref).max() < 1e-12

    def test_that_a_changed_weight_changes_the_formulation_hash(self) -> None:
        a = build_ocp(MpcConfig(horizon=5, n_obstacles=1))
        b = build_ocp(MpcConfig(horizon=5, n_obstacles=1, q_u=(10.0, 10.0, 10.0, 11.0)))
        c = build_ocp(MpcConfig(horizon=5, n_obstacles=1, body_radius_m=0.7, v_max_m_s=0.3))
        assert a.formulation_hash != b.formulation_hash
        assert c is a  # carrot speed and inflation are outside the compiled problem
