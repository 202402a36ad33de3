"""Issue 25: the thrust curve measured from two hover points (PX4's THR_MDL_FAC model, sans-IO).

The vehicle here is the `px4` preset's propulsion (F_max 36 N, a rotor curve k = 0.35): hover setpoints
are what that vehicle needs, so the fit must find the mass and thrust it was built from."""

from __future__ import annotations

import pytest

from aerocommon.constants import STANDARD_GRAVITY_M_S2 as G0
from gcs.force import ThrustMapConfig
from gcs.force.thrust import ThrustMapping
from gcs.force.thrust_model import HoverAverager, HoverPoint, ThrustCurve, fit_two_hovers
from gcs.force.thrust_probe import ThrustProbe

F_MAX, K = 36.0, 0.35
ROTOR = ThrustCurve(0.0, K)  # an untuned PX4 (THR_MDL_FAC 0) over a convex rotor


def _hover(curve: ThrustCurve, mass_kg: float, std: float = 0.002) -> HoverPoint:
    return HoverPoint(curve.setpoint(mass_kg * G0 / F_MAX), std, 200)


class TestCurve:
    def test_that_px4_s_mixer_inverse_makes_a_tuned_vehicle_linear(self) -> None:
        tuned = ThrustCurve(0.35)
        for t in (0.0, 0.2, 0.55, 0.95, 1.0):
            assert tuned.fraction(t) == pytest.approx(t, abs=1e-12)
        assert ThrustCurve(0.3).motor_command(0.5) == pytest.approx(0.5734, abs=1e-4)  # 0.3 u^2 + 0.7 u = 0.5

    def test_that_setpoint_inverts_fraction_on_an_untuned_vehicle(self) -> None:
        for t in (0.05, 0.3, 0.586, 0.9):
            assert ROTOR.setpoint(ROTOR.fraction(t)) == pytest.approx(t, abs=1e-12)
        assert ROTOR.fraction(0.95) * F_MAX == pytest.approx(33.6, abs=0.05)  # the true maximum

    def test_that_a_factor_outside_0_1_is_refused(self) -> None:
        with pytest.raises(ValueError, match="thr_mdl_fac"):
            ThrustCurve(1.5)

    def test_that_the_mapping_follows_the_curve_and_stays_linear_by_default(self) -> None:
        lin = ThrustMapping(ThrustMapConfig(empty_mass_kg=1.84, hover_thrust=0.5))
        assert lin.normalise(1.84 * G0).thrust == pytest.approx(0.5) and lin.to_newton(0.25) == pytest.approx(0.25 * 1.84 * G0 / 0.5)
        hover = ROTOR.setpoint(1.84 * G0 / F_MAX)
        m = ThrustMapping(ThrustMapConfig(empty_mass_kg=1.84, hover_thrust=hover, rotor_curve_factor=K))
        assert m.newton_per_unit == pytest.approx(F_MAX)
        assert m.thrust_max_n == pytest.approx(F_MAX * ROTOR.fraction(0.95))
        assert m.normalise(25.0).thrust == pytest.approx(ROTOR.setpoint(25.0 / F_MAX))
        assert m.normalise(40.0).saturated == 1 and m.normalise(-1.0).saturated == -1


class TestTwoHoverFit:
    @pytest.mark.parametrize(("mass_kg", "payload_kg"), [(1.84, 0.45), (1.84, 0.9), (2.3, 0.2)])
    def test_that_mass_and_max_thrust_are_found_within_their_bounds(self, mass_kg: float, payload_kg: float) -> None:
        fit = fit_two_hovers(ROTOR, _hover(ROTOR, mass_kg), _hover(ROTOR, mass_kg + payload_kg), payload_kg, 0.01,
                             margin=1.3, cmd_max=0.95)
        assert fit is not None
        assert fit.mass_kg == pytest.approx(mass_kg, rel=1e-6) and fit.max_thrust_n == pytest.approx(F_MAX, rel=1e-6)
        assert fit.mass_lo_kg < mass_kg < fit.mass_hi_kg and fit.max_thrust_lo_n < F_MAX < fit.max_thrust_hi_n
        true_capacity = F_MAX * ROTOR.fraction(0.95) / 1.3 / G0 - mass_kg
        assert fit.capacity_lo_kg < true_capacity

    def test_that_the_capacity_check_goes_both_ways_on_px4(self) -> None:
        """0.45 kg fits under the fit's lower bound, 0.9 kg does not; a 2.3 kg vehicle still carries 0.2 kg."""
        def cap(mass_kg: float, payload_kg: float) -> float:
            fit = fit_two_hovers(ROTOR, _hover(ROTOR, mass_kg), _hover(ROTOR, mass_kg + payload_kg), payload_kg,
                                 0.01, margin=1.3, cmd_max=0.95)
            assert fit is not None
            return fit.capacity_lo_kg
        assert cap(1.84, 0.45) > 0.45
        assert cap(1.84, 0.9) < 0.9
        assert cap(2.3, 0.2) > 0.2

    def test_that_a_noisier_hover_widens_the_bounds(self) -> None:
        quiet = fit_two_hovers(ROTOR, _hover(ROTOR, 1.84, 0.001), _hover(ROTOR, 2.29, 0.001), 0.45, 0.005,
                               margin=1.3, cmd_max=0.95)
        noisy = fit_two_hovers(ROTOR, _hover(ROTOR, 1.84, 0.004), _hover(ROTOR, 2.29, 0.004), 0.45, 0.005,
                               margin=1.3, cmd_max=0.95)
        assert quiet is not None and noisy is not None
        assert noisy.mass_hi_kg - noisy.mass_lo_kg > 2.0 * (quiet.mass_hi_kg - quiet.mass_lo_kg)
        assert noisy.capacity_lo_kg < quiet.capacity_lo_kg

    def test_that_a_linear_assumption_on_a_convex_rotor_is_caught_by_a_wider_curve_range(self) -> None:
        lin = ThrustCurve(0.0)
        te, tl = _hover(ROTOR, 1.84), _hover(ROTOR, 2.29)
        fixed = fit_two_hovers(lin, te, tl, 0.45, 0.01, margin=1.3, cmd_max=0.95)
        ranged = fit_two_hovers(lin, te, tl, 0.45, 0.01, margin=1.3, cmd_max=0.95, k_range=(0.0, 0.5))
        assert fixed is not None and ranged is not None
        assert fixed.mass_kg > 1.1 * 1.84  # the secant's error the issue reports, now in the mass
        assert ranged.mass_lo_kg < 1.84 < ranged.mass_hi_kg

    def test_that_no_thrust_step_gives_no_fit(self) -> None:
        p = _hover(ROTOR, 1.84)
        assert fit_two_hovers(ROTOR, p, p, 0.45, 0.01, margin=1.3, cmd_max=0.95) is None


class TestHoverAverager:
    def test_that_only_still_samples_count(self) -> None:
        avg = HoverAverager(max_speed_m_s=0.1, min_samples=5)
        for k in range(10):
            avg.add(0.58 + (0.004 if k % 2 else -0.004), 0.02)
        avg.add(0.9, 0.5)  # climbing: not a hover
        avg.add(float("nan"), 0.0)
        p = avg.point
        assert p is not None and p.samples == 10 and p.thrust == pytest.approx(0.58)
        assert 0.0 < p.std_err < 0.004
        avg.reset()
        assert avg.point is None

    def test_that_the_end_of_a_climbs_braking_is_not_the_hover(self) -> None:
        """After a climb the vehicle brakes below the hover's thrust while |v_z| is already under 0.1 m/s: with
        the samples' times, the first `settle_s` of stillness are skipped (they biased the loaded point low)."""
        avg = HoverAverager(max_speed_m_s=0.1, min_samples=5, settle_s=0.5)
        avg.add(0.50, 0.4, 0.0)  # climbing
        for k in range(1, 151):  # 1.5 s at 100 Hz: 0.3 s of braking (thrust 0.50), then the hover (0.60)
            t = 0.01 * k
            avg.add(0.50 if t < 0.3 else 0.60, 0.05, t)
        p = avg.point
        assert p is not None and p.thrust == pytest.approx(0.60) and p.samples == 100


def test_that_a_measured_hover_reanchors_the_mapping() -> None:
    """The saved MPC_THR_HOVER (0.6, rounded) is not the loaded vehicle's: after the weigh hover the thrust
    the feed-forward asks for the loaded weight is the thrust that held it."""
    m = ThrustMapping(ThrustMapConfig(empty_mass_kg=1.84, hover_thrust=0.6, rotor_curve_factor=K))
    held = ROTOR.setpoint(2.04 * G0 / F_MAX)
    assert m.normalise(2.04 * G0).thrust != pytest.approx(held, abs=0.01)
    m.reanchor(held, 2.04 * G0)
    assert m.normalise(2.04 * G0).thrust == pytest.approx(held, abs=1e-9)
    with pytest.raises(ValueError, match="reanchor"):
        m.reanchor(0.0, 20.0)


class TestProbeOnAnUntunedVehicle:
    """The probe as the GCS builds it: THR_MDL_FAC 0 read, the rotors' curve not in the mission file."""

    @staticmethod
    def _probe(file_mass_kg: float, true_mass_kg: float, payload_kg: float, k: float | None = None) -> ThrustProbe:
        probe = ThrustProbe(ThrustCurve(0.0, k), file_mass_kg, 0.95, 1.3)
        for mass, avg in ((true_mass_kg, probe.empty), (true_mass_kg + payload_kg, probe.loaded)):
            t = ROTOR.setpoint(mass * G0 / F_MAX)
            for i in range(40):
                avg.add(t + 0.002 * (-1) ** i, 0.0)
        return probe

    def test_that_a_nominal_vehicle_is_weighed_within_10_percent_and_not_warned_about(self) -> None:
        probe = self._probe(1.84, 1.84, 0.45)
        v = probe.verdict(0.45, 0.01)
        assert v is not None and v.ok and v.mass_warning is None
        assert v.fit.mass_kg == pytest.approx(1.84, rel=0.10)
        assert v.fit.mass_lo_kg < 1.84 < v.fit.mass_hi_kg

    def test_that_a_vehicle_heavier_than_its_file_is_named_once_the_rotor_curve_is_known(self) -> None:
        unknown = self._probe(1.84, 2.3, 0.2).verdict(0.2, 0.01)
        assert unknown is not None and unknown.ok
        assert unknown.fit.mass_lo_kg < 1.84 and unknown.mass_warning is None  # 0.2 kg cannot tell k from m
        known = self._probe(1.84, 2.3, 0.2, k=K).verdict(0.2, 0.01)
        assert known is not None and known.ok
        assert known.mass_warning is not None and "1.84 kg" in known.mass_warning
        assert known.fit.mass_kg == pytest.approx(2.3, rel=0.01)

    def test_that_a_payload_beyond_the_fitted_thrust_is_refused(self) -> None:
        v = self._probe(1.84, 1.84, 0.9).verdict(0.9, 0.01)
        assert v is not None and not v.ok and "fitted from the empty and loaded hover" in v.text
