"""sim.realism (issue 12), sans-IO: presets, estimator statistics, thrust model, hover-thrust estimator,
the gripper's own beta, PX4's rate limiter. Real Simulation (pybullet DIRECT) where physics is measured."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hil_sim.config.realism import EstimatorRealism, EstimatorReset, GripperRealism, PropulsionRealism, RealismConfig
from hil_sim.config.sim import SimConfig
from hil_sim.px4.autopilot import Autopilot
from hil_sim.px4.flight_stack import AttitudeSetpoint
from hil_sim.px4.realism import (
    EstimatorModel,
    GripperBetaEstimate,
    HoverThrustEstimator,
    hover_thrust_for,
    mixer_command,
    thrust_fraction,
)
from hil_sim.px4.snapshot import VehicleSnapshot
from hil_sim.px4.vehicle import px4_simulation
from hil_sim.server.link_rate import LinkRateLimiter


def _snap(t: float, z: float = 0.0, vz: float = 0.0) -> VehicleSnapshot:
    return VehicleSnapshot(t, (1.0, 2.0, z), (0.0, 0.0, vz), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, True)


class TestPresets:
    def test_that_a_preset_fills_defaults_and_explicit_fields_override(self) -> None:
        assert RealismConfig().preset == "px4" and SimConfig().realism.frames.boot_relative  # the default
        ideal = RealismConfig(preset="ideal")
        assert not ideal.frames.boot_relative and not ideal.estimator.active and ideal.link.data_rate_b_s is None
        px4 = RealismConfig.model_validate({"preset": "px4", "estimator": {"delay_s": 0.05}})
        assert px4.frames.boot_relative and px4.propulsion.hover_estimator and px4.gripper.estimated_beta
        assert px4.estimator.delay_s == 0.05 and px4.estimator.pos_noise_std_m == 0.02  # override + preset
        gps = RealismConfig(preset="px4_gps")
        assert gps.estimator.pos_bias_std_m >= 1.0

    def test_that_bad_realism_fields_are_named(self) -> None:
        with pytest.raises(ValidationError, match=r"realism\.estimator\.bogus"):
            SimConfig.model_validate({"realism": {"preset": "px4", "estimator": {"bogus": 1}}})
        with pytest.raises(ValidationError, match="preset"):
            SimConfig.model_validate({"realism": {"preset": "friendly"}})
        with pytest.raises(ValidationError, match="custom"):
            RealismConfig.model_validate({"link": {"kind": "custom"}})

    def test_that_link_kinds_give_px4_data_rates(self) -> None:
        radio = RealismConfig.model_validate({"link": {"kind": "radio"}}).link
        assert radio.data_rate_b_s == 2880.0 and radio.capacity_b_s == 5760.0  # baud / 20, baud / 10
        assert RealismConfig.model_validate({"link": {"kind": "usb"}}).link.baud_rate == 921_600


class TestEstimator:
    def test_that_velocity_noise_has_the_configured_std_and_position_noise_is_filtered(self) -> None:
        est = EstimatorModel(EstimatorRealism(pos_noise_std_m=0.02, vel_noise_std_m_s=0.05), seed=3)
        xs = np.array([est.update(_snap(i * 0.01)).position_m for i in range(5000)])
        vs = np.array([est.update(_snap(50 + i * 0.01)).velocity_m_s for i in range(20000)])  # tau 0.25 s
        pos_std = np.std(xs - (1.0, 2.0, 0.0), axis=0)
        assert (pos_std > 0.001).all() and (pos_std < 0.02).all()  # a 10 Hz fix's noise through the fusion
        assert np.std(vs, axis=0) == pytest.approx([0.05] * 3, rel=0.15)
        assert np.abs(np.mean(xs - (1.0, 2.0, 0.0), axis=0)).max() < 0.01  # no bias configured

    def test_that_a_velocity_error_integrates_into_the_position_error(self) -> None:
        """Accelerometer bias only, fusion nearly off: e_p(t) - e_p(0) = integral of e_v."""
        cfg = EstimatorRealism(vel_bias_std_m_s=0.5, correction_bandwidth_rad_s=0.01, bias_tau_s=30.0)
        est = EstimatorModel(cfg, seed=2)
        dt = 0.004
        out = [est.update(_snap(i * dt)) for i in range(5000)]  # 20 s at the control rate
        ep = np.array([o.position_m[0] - 1.0 for o in out])
        ev = np.array([o.velocity_m_s[0] for o in out])
        integral = np.concatenate([[0.0], np.cumsum(ev[1:] * dt)])
        assert abs(ep[-1] - ep[0]) > 1e-3  # it really drifted
        assert ep[-1] - ep[0] == pytest.approx(integral[-1], rel=0.05)

    def test_that_the_position_error_follows_the_aiding_sensor(self) -> None:
        cfg = EstimatorRealism(pos_bias_std_m=0.05, bias_tau_s=2.0, correction_bandwidth_rad_s=2.0)
        est = EstimatorModel(cfg, seed=1)
        out = [est.update(_snap(i * 0.01)) for i in range(30000)]
        ep = np.array([o.position_m[0] - 1.0 for o in out])
        ev = np.array([o.velocity_m_s[0] for o in out])
        assert np.std(ep) == pytest.approx(0.05, rel=0.3)
        slope = np.diff(ep) / 0.01  # the velocity error is the position error's rate plus the fusion's pull
        assert np.corrcoef(slope, ev[1:])[0, 1] > 0.5

    def test_that_the_estimate_lags_truth_by_the_configured_delay(self) -> None:
        est = EstimatorModel(EstimatorRealism(delay_s=0.03))
        out = [est.update(_snap(i * 0.01, z=1.0 * i * 0.01, vz=1.0)) for i in range(200)]
        lag = [o.t_s - o.position_m[2] for o in out[10:]]  # z(t) = t: the lag is t - z_est
        assert np.mean(lag) == pytest.approx(0.03, abs=0.002)

    def test_that_the_bias_drifts_with_the_configured_std_and_resets_jump(self) -> None:
        cfg = EstimatorRealism(pos_bias_std_m=0.05, bias_tau_s=2.0, correction_bandwidth_rad_s=3.0, resets=(EstimatorReset(t_s=290.0, jump_m=(0.5, 0.0, 0.0)),))
        est = EstimatorModel(cfg, seed=1)
        xs = np.array([est.update(_snap(i * 0.05)).position_m[0] - 1.0 for i in range(6000)])
        assert np.std(xs[:5800]) == pytest.approx(0.05, rel=0.25)
        assert est.reset_counter == 1 and np.mean(xs[-50:]) - np.mean(xs[5750:5800]) == pytest.approx(0.5, abs=0.1)


class TestPropulsion:
    def test_that_thr_mdl_fac_inverts_a_matching_rotor_curve(self) -> None:
        for t in (0.1, 0.4, 0.7, 1.0):
            assert thrust_fraction(t, 0.35, 0.35) == pytest.approx(t, abs=1e-9)
            u = mixer_command(t, 0.6)
            assert 0.6 * u * u + 0.4 * u == pytest.approx(t)

    @pytest.mark.parametrize("preset", ["ideal", "px4"])
    def test_that_a_linear_thrust_map_is_wrong_by_the_configured_amount(self, preset: str) -> None:
        cfg = SimConfig(realism=RealismConfig(preset=preset), payload={"enabled": False})  # type: ignore[arg-type]
        t_cmd = 0.7
        with px4_simulation(cfg, egl=False) as sim:
            Autopilot(sim)  # installs the thrust model
            sim.flight.arm()
            sim.flight.set_setpoint(AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), t_cmd))
            sim.step_for(0.3)
            v0, t0 = sim.truth().velocity_m_s[2], sim.t_s
            sim.step_for(0.3)
            v1 = sim.truth().velocity_m_s[2]
            acc = (v1 - v0) / (sim.t_s - t0)
        pr = cfg.realism.propulsion
        frac = thrust_fraction(t_cmd, pr.thr_mdl_fac, pr.rotor_curve_factor)
        w_frac = cfg.vehicle.mass_kg * 9.81 / cfg.vehicle.max_total_thrust_n
        drag = cfg.vehicle.linear_drag_n_s_m[2] * 0.5 * (v0 + v1) / cfg.vehicle.mass_kg
        expected = 9.81 * (frac / w_frac - 1.0) - drag
        linear = 9.81 * (t_cmd / w_frac - 1.0) - drag  # what a GCS assuming thrust = t * max predicts
        assert acc == pytest.approx(expected, abs=0.15)
        if preset == "px4":
            assert linear - acc > 1.0  # 0.35 of the curve quadratic: 1.4 m/s^2 less than linear
        else:
            assert acc == pytest.approx(linear, abs=0.15)

    def test_that_the_hover_estimate_converges_in_flight_and_mpc_thr_hover_stays(self) -> None:
        realism = RealismConfig.model_validate({"preset": "px4", "propulsion": {"mpc_thr_hover_init": 0.5}})
        cfg = SimConfig(realism=realism, payload={"enabled": False})  # type: ignore[arg-type]
        pr = cfg.realism.propulsion
        truth = hover_thrust_for(cfg.vehicle.mass_kg * 9.81 / cfg.vehicle.max_total_thrust_n,
                                 pr.thr_mdl_fac, pr.rotor_curve_factor)
        with px4_simulation(cfg, egl=False) as sim:
            ap = Autopilot(sim)
            assert ap.commander.params["MPC_THR_HOVER"] == pytest.approx(0.5)
            ap.tick()
            ap.commander.arm(sim.t_s)
            ap.commander.takeoff(sim.t_s, 2.0)
            for _ in range(800):  # 8 s at the autopilot's 100 Hz
                sim.step_for(0.01)
                ap.tick()
            assert ap.realism.hte is not None
            assert ap.realism.hte.hover_thrust == pytest.approx(truth, abs=0.01)
            assert sim.flight.hover_thrust == ap.realism.hte.hover_thrust  # the flight stack flies on it
            assert ap.commander.params["MPC_THR_HOVER"] == 0.5  # PX4 keeps the estimate on uORB
            assert abs(truth - 0.5) > 0.05  # it really had to move

    def test_that_the_hover_estimate_moves_after_a_payload_pickup(self) -> None:
        """Closed loop on a point mass: hover thrust rises 10.9 % (0.2 kg on 1.84 kg) at t = 10 s."""
        pr = PropulsionRealism(hover_estimator=True)
        g = 9.81
        hte = HoverThrustEstimator(pr, g, tuned_hover=0.5)
        rng = np.random.default_rng(0)
        vz, dt, true_h = 0.0, 0.01, 0.586
        history = []
        for i in range(2000):
            if i == 1000:
                true_h *= 2.04 / 1.84
            thrust = hte.hover_thrust * (1.0 - 0.5 * vz / g)  # PX4's velocity loop uses the estimate
            acc = g * (thrust / true_h - 1.0)
            vz += acc * dt
            hte.update(dt, thrust, acc + float(rng.normal(0.0, 0.3)), vz, in_air=True)
            history.append(hte.hover_thrust)
        assert history[999] == pytest.approx(0.586, abs=0.01)
        assert history[1000 + 500] == pytest.approx(0.586 * 2.04 / 1.84, abs=0.015)  # within 5 s


class TestGripperKnowledge:
    def test_that_the_controller_beta_follows_its_own_time_constant(self) -> None:
        est = GripperBetaEstimate.of(GripperRealism(estimated_beta=True, tau_error_fraction=0.2), 0.4, 1.0)
        for _ in range(40):
            est.step(0.01, close_commanded=True)
        assert est.beta == pytest.approx(math.exp(-0.4 / 0.48), rel=1e-6)  # true model: exp(-1)
        assert abs(est.beta - math.exp(-1.0)) > 0.05


class TestRateLimiter:
    def test_that_rate_mult_fits_the_data_rate_and_keeps_heartbeat(self) -> None:
        lim = LinkRateLimiter(2880.0)
        intervals = {0: 1.0, 30: 0.01, 32: 1 / 30}
        for mid, size in ((0, 21), (30, 40), (32, 40)):
            lim.record(mid, size)
        mult = lim.update_rate_mult(0.0, intervals)
        assert mult == pytest.approx((2880 - 21) / (4000 + 1200), rel=1e-6)
        sent = sum(lim.admit(i * 0.01, 30, 0.01) for i in range(1000))
        assert sent == pytest.approx(100 * mult * 10, rel=0.15)
        assert all(lim.admit(i * 0.01, 0, 1.0) for i in range(10))
