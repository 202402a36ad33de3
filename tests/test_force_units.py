"""Unit tests of the force-control building blocks (gcs/force)."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from gcs.force import (
    ContactDetector,
    ForceControlConfig,
    ForceFilter,
    ForceTracker,
    GraspVerdict,
    LoadCellMonitor,
    MassFeedForward,
    PayloadWeigher,
    SlidingModeAltitude,
    SteadyStateDetector,
    StiffnessEstimator,
    ThrustMapConfig,
    ThrustMapping,
    sat,
    sign,
)

G0 = 9.80665


def _smc(switching: str = "sat") -> SlidingModeAltitude:
    return SlidingModeAltitude(3.0, 4.0, 0.8, switching, G0, 0.0, 100.0)  # type: ignore[arg-type]


class TestSlidingModeAltitude:
    def test_that_zero_error_gives_hover_thrust_minus_contact_force(self) -> None:
        out = _smc().position(1.0, 1.0, 0.0, 2.0, 1.84)
        assert out.thrust_n == pytest.approx(1.84 * G0 - 2.0)
        assert out.s_m_s == 0.0 and out.saturated == 0

    def test_that_being_below_the_reference_adds_thrust_enu_up(self) -> None:
        below = _smc().position(1.0, 0.9, 0.0, 0.0, 1.84)
        above = _smc().position(1.0, 1.1, 0.0, 0.0, 1.84)
        assert below.thrust_n > 1.84 * G0 > above.thrust_n
        # inside the boundary layer: m (c de + eta s / eps) with s = c e
        assert below.thrust_n - 1.84 * G0 == pytest.approx(1.84 * (4.0 / 0.8) * 3.0 * 0.1)

    def test_that_sat_and_sign_agree_outside_the_boundary_layer(self) -> None:
        a = _smc("sat").position(5.0, 0.0, 0.0, 0.0, 1.0)
        b = _smc("sign").position(5.0, 0.0, 0.0, 0.0, 1.0)
        assert a.thrust_n == pytest.approx(b.thrust_n)
        assert sat(0.3) == 0.3 and sat(-4.0) == -1.0 and sign(-0.01) == -1.0 and sign(0.0) == 0.0

    def test_that_the_closed_loop_has_poles_minus_3_and_minus_5(self) -> None:
        """z'' = (u_T - m g0)/m with (40): z'' + 8 z' + 15 z = 15 z_r; step of 0.1 m."""
        smc, m, z, vz, dt = _smc(), 1.84, 0.0, 0.0, 1e-4
        for _ in range(round(1.0 / dt)):
            u = smc.position(0.1, z, vz, 0.0, m).thrust_n
            vz += (u - m * G0) / m * dt
            z += vz * dt
        expected = 0.1 * (1.0 - 2.5 * math.exp(-3.0) + 1.5 * math.exp(-5.0))
        assert z == pytest.approx(expected, rel=2e-3)

    def test_that_thrust_is_clamped_and_flagged(self) -> None:
        smc = SlidingModeAltitude(3.0, 4.0, 0.8, "sat", G0, 12.0, 20.0)
        assert smc.position(10.0, 0.0, 0.0, 0.0, 1.84).saturated == 1
        assert smc.position(-10.0, 0.0, 0.0, 0.0, 1.84).thrust_n == 12.0  # m (g0 - eta) = 10.7 N < 12
        with pytest.raises(ValueError, match="switching"):
            SlidingModeAltitude(3.0, 4.0, 0.8, "tanh", G0, 0.0, 1.0)  # type: ignore[arg-type]


class TestForceTracker:
    def test_that_it_is_eq41_pi(self) -> None:
        tr = ForceTracker(0.03, 0.05, -1.0, 1.0)
        x1 = tr.step(0.01, 2.0)
        assert x1 == pytest.approx(0.03 * 2.0 + 0.05 * 2.0 * 0.01)
        x2 = tr.step(0.01, 1.0)
        assert x2 == pytest.approx(0.03 * 1.0 + 0.05 * 3.0 * 0.01)

    def test_that_the_integrator_does_not_wind_up_at_the_clamp(self) -> None:
        tr = ForceTracker(0.03, 0.05, -0.02, 0.08)
        for _ in range(10_000):
            tr.step(0.01, 2.0)
        assert tr.x_ref_m == pytest.approx(0.08)
        assert tr.w_m <= 0.08 - 0.03 * 2.0 + 0.05 * 2.0 * 0.01 + 1e-9
        # the error reverses: the output leaves the clamp at once
        assert tr.step(0.01, -0.5) < 0.08 - 0.01

    def test_that_saturated_thrust_stops_integration_in_the_blocked_direction(self) -> None:
        tr = ForceTracker(0.03, 0.05, -1.0, 1.0)
        tr.step(0.01, 1.0, thrust_saturated=-1)
        assert tr.w_m == 0.0
        tr.step(0.01, -1.0, thrust_saturated=-1)
        assert tr.w_m < 0.0

    def test_that_changing_the_gain_scale_is_bumpless(self) -> None:
        tr = ForceTracker(0.03, 0.05, -1.0, 1.0)
        for _ in range(50):
            tr.step(0.01, 0.4)
        before = tr.x_ref_m
        after = tr.step(0.0, 0.4, gain_scale=0.1)
        assert after == pytest.approx(before)


class TestSignals:
    def test_that_stiffness_is_recovered_from_motion_and_held_when_still(self) -> None:
        est = StiffnessEstimator(window=20, k_init_n_m=190.0)
        for i in range(40):
            x = 0.02 + 0.0005 * i
            est.update(x, 4000.0 * x)
        assert est.k_n_m == pytest.approx(4000.0, rel=0.02)
        for i in range(200):
            est.update(0.04, 160.0 + 0.02 * math.sin(i))   # still, with force noise
        assert est.k_n_m > 1000.0

    def test_that_contact_needs_force_above_delta_and_rising(self) -> None:
        det = ContactDetector(0.05)
        assert not det.update(0.0, 0.04, 1.0)
        assert not det.update(0.01, 0.06, -1.0)
        assert det.update(0.02, 0.06, 0.5) and det.contact_t_s == 0.02
        assert not det.update(0.03, 0.1, 0.5)                 # only the first detection fires

    def test_that_filter_tracks_a_ramp_rate(self) -> None:
        flt = ForceFilter(0.05)
        for k in range(200):
            flt.update(0.01 * k, 0.5 * 0.01 * k)
        assert flt.rate_n_s == pytest.approx(0.5, rel=1e-3)

    def test_that_monitor_flags_nan_and_staleness_with_reasons(self) -> None:
        mon = LoadCellMonitor(0.2)
        mon.reset(0.0)
        mon.sample(0.1, 1.0)
        assert mon.check(0.3) is None
        reason = mon.check(0.31)
        assert reason is not None and "stale" in reason and "0.2" in reason
        mon2 = LoadCellMonitor(0.2)
        mon2.sample(0.0, math.nan)
        assert "not finite" in (mon2.check(0.0) or "")

    def test_that_steady_state_must_hold(self) -> None:
        det = SteadyStateDetector(0.05, 0.3, 0.2)
        assert not det.update(0.0, 0.01, 0.0)
        assert not det.update(0.1, 0.01, 0.0)
        assert det.update(0.2, 0.01, 0.0)
        assert not det.update(0.21, 0.2, 0.0)


class TestThrustAndMass:
    def test_that_hover_maps_to_hover_thrust(self) -> None:
        tm = ThrustMapping(ThrustMapConfig(empty_mass_kg=1.84, hover_thrust=0.42))
        assert tm.normalise(1.84 * G0).thrust == pytest.approx(0.42)
        assert tm.normalise(2 * 1.84 * G0).thrust == pytest.approx(0.84)
        assert tm.normalise(1e3).saturated == 1 and tm.normalise(0.0).saturated == -1

    def test_that_max_thrust_overrides_and_nan_is_rejected(self) -> None:
        tm = ThrustMapping(ThrustMapConfig(max_thrust_n=36.0))
        assert tm.normalise(18.0).thrust == pytest.approx(0.5)
        with pytest.raises(ValueError, match="thrust_n"):
            tm.normalise(math.nan)

    def test_that_mass_feed_forward_adds_and_clears(self) -> None:
        mff = MassFeedForward(1.84)
        mff.set_payload(0.2)
        assert mff.mass_kg == pytest.approx(2.04)
        mff.clear()
        assert mff.mass_kg == 1.84
        with pytest.raises(ValueError, match="payload_mass_kg"):
            mff.set_payload(-1.0)

    def test_that_weigher_sees_a_200_g_payload_and_an_empty_gripper(self) -> None:
        held, empty = PayloadWeigher(0.3, 1.0), PayloadWeigher(0.3, 1.0)
        held.start(10.0)
        empty.start(10.0)
        for k in range(200):
            t = 10.0 + 0.01 * k
            r1 = held.update(t, -0.2 * G0 - (3.0 if k < 20 else 0.0))   # lift jerk ignored (settle)
            r2 = empty.update(t, 0.01 * math.sin(k))
        assert r1.verdict is GraspVerdict.HELD and r1.payload_mass_kg == pytest.approx(0.2, rel=1e-6)
        assert r2.verdict is GraspVerdict.NOT_HELD and r2.payload_mass_kg == 0.0

    def test_that_config_rejects_unknown_keys_and_inconsistent_limits(self) -> None:
        with pytest.raises(ValidationError):
            ForceControlConfig(kp=0.03)  # type: ignore[call-arg]
        with pytest.raises(ValidationError, match="z_ref_min_m"):
            ForceControlConfig(z_ref_min_m=0.1, z_ref_max_m=0.05)
        assert ForceControlConfig().c == 3.0 and ForceControlConfig().k_i == 0.05
