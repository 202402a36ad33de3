"""Force control closed over the UG plant (hil_sim's gripper model) with load-cell noise."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from gcs.force import (
    ForceCommand,
    ForceControlConfig,
    ForceController,
    ForcePhase,
    GraspVerdict,
    PayloadWeigher,
)
from hil_sim.physics.gripper import UgGripper, UgParams
from scenarios.force import ForcePlant, ScenarioRun, run_force_scenario, scenario_summary

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module", name="runs")
def fixture_runs() -> dict[int, ScenarioRun]:
    return {seed: run_force_scenario(seed=seed, duration_s=24.0) for seed in SEEDS}


class TestForceLoopOnUgPlant:
    @pytest.mark.parametrize("seed", SEEDS)
    def test_that_force_settles_and_gripper_closes_in_time(self, runs: dict[int, ScenarioRun], seed: int) -> None:
        run = runs[seed]
        s = scenario_summary(run)
        assert run.contact_time_s is not None
        assert s["settle_time_s"] is not None and s["settle_time_s"] - run.contact_time_s <= 4.0
        assert s["close_time_s"] is not None and s["close_time_s"] - run.contact_time_s <= 6.0
        assert run.closed_time_s is not None                   # reached CLOSED while in force mode

    @pytest.mark.parametrize("seed", SEEDS)
    def test_that_jamming_is_tracked_without_spike_or_contact_loss(self, runs: dict[int, ScenarioRun],
                                                                   seed: int) -> None:
        s = scenario_summary(runs[seed])
        assert s["jam_duration_s"] >= 15.0
        assert s["force_rms_error_n"] <= 0.3
        assert s["force_min_during_jam_n"] >= 0.5
        assert s["force_max_n"] <= 5.0
        # goal beyond the bounds: better than the reference's descending-model row (0.16 N, 4.2 N)
        assert s["force_rms_error_n"] < 0.16 and s["force_max_n"] < 4.0
        assert s["descent_during_jam_m"] > 0.01                # the vehicle descends, as the paper says

    def test_that_sat_reduces_chatter_relative_to_sign(self) -> None:
        """(38) vs (37) in the printed law, where the reaching law acts in contact too."""
        sign_run = run_force_scenario(ForceControlConfig(switching="sign", contact_law="position"), seed=0,
                                      duration_s=8.0)
        sat_run = run_force_scenario(ForceControlConfig(contact_law="position"), seed=0, duration_s=8.0)
        ch_sat = scenario_summary(sat_run)["chatter_index"]
        ch_sign = scenario_summary(sign_run)["chatter_index"]
        ratio = ch_sign / ch_sat
        assert ratio > 20.0, f"sign/sat chatter ratio {ratio:.1f}"

    def test_that_anticipating_the_shrinkage_beats_plain_table_2(self) -> None:
        """The shrink feed-forward serves the printed law ((41) -> z_ref -> (40)) through the jamming."""
        ff = run_force_scenario(ForceControlConfig(contact_law="position"), seed=0, duration_s=24.0)
        plain = run_force_scenario(ForceControlConfig(contact_law="position", shrink_feedforward_m=0.0), seed=0,
                                   duration_s=24.0)
        assert scenario_summary(ff)["force_rms_error_true_n"] < scenario_summary(plain)["force_rms_error_true_n"]

    def test_that_the_direct_law_holds_the_force_on_a_hard_stop_whatever_the_altitude_says(self) -> None:
        """While jamming the direct law never reads the altitude: a 2 cm/s drift of the altitude it is given
        (what EKF2's error does over seconds) leaves the force where (40)'s altitude terms would move it."""
        def run(law: str) -> float:
            cfg = ForceControlConfig(contact_law=law)  # type: ignore[arg-type]
            ctl = ForceController(cfg)
            ctl.reset(0.0)
            ctl.phase, ctl.z_contact_m, ctl.close_sent = ForcePhase.TRACKING, 0.0, True
            ctl.contact.contact_t_s = 0.0
            f, worst = 2.0, 0.0
            for k in range(1, 501):  # 5 s on a rigid stop: the force is what the thrust leaves of the weight
                t = 0.01 * k
                cmd = ctl.step(t, f, -0.02 * t, 0.0)
                f = max(0.0, ctl.mass.mass_kg * cfg.g0_m_s2 - cmd.thrust_n)
                worst = max(worst, abs(f - cfg.nominal_force_n)) if t > 1.0 else worst
            return worst
        assert run("direct") < 0.2
        assert run("position") > 1.0

    def test_that_the_feed_forward_does_not_hurt_when_the_contact_model_needs_a_climb(self) -> None:
        s = scenario_summary(run_force_scenario(seed=0, duration_s=24.0, ug=UgParams(force_law="eq1")))
        assert s["force_rms_error_n"] <= 0.3 and s["force_max_n"] <= 5.0


def _drive(ctl: ForceController, plant: ForcePlant, t0: float, t1: float,
           sample: Callable[[float, float], float | None] | None = None) -> list[tuple[float, ForceCommand]]:
    """Run the loop from t0 to t1; ``sample(t, f)`` may replace or drop (None) the load-cell value."""
    out: list[tuple[float, ForceCommand]] = []
    for k in range(round((t1 - t0) / 0.01)):
        t = t0 + 0.01 * k
        f: float | None = plant.load_cell_n()
        if sample is not None and f is not None:
            f = sample(t, f)
        cmd = ctl.step(t, f, plant.z_m, plant.vz_m_s, beta=plant.gripper.beta,
                       gripper_state=int(plant.gripper.state))
        if cmd.close_gripper:
            plant.gripper.command(True)
        plant.set_thrust(cmd.thrust_n)
        out.append((plant.z_m, cmd))
        for _ in range(10):
            plant.step(0.001)
    return out


class TestBadLoadCell:
    @pytest.mark.parametrize("kind", ["nan", "stale"])
    def test_that_bad_readings_stop_force_mode_hold_altitude_and_do_not_close(self, kind: str) -> None:
        plant = ForcePlant(UgGripper(), seed=3)
        ctl = ForceController()
        ctl.reset(0.0)
        _drive(ctl, plant, 0.0, 1.0)                       # tracking, not yet steady enough to close
        assert ctl.phase is ForcePhase.TRACKING and not ctl.close_sent

        def bad(t: float, f: float) -> float | None:
            if kind == "nan":
                return math.nan if t >= 1.0 else f
            return None                                     # no status at all

        log = _drive(ctl, plant, 1.0, 5.0, bad)
        faults = [(i, c) for i, (_, c) in enumerate(log) if c.phase is ForcePhase.FAULT]
        assert faults, "no fault raised"
        i0, first = faults[0]
        if kind == "nan":
            assert i0 == 0 and "not finite" in (first.fault or "")
        else:
            assert 0.19 <= first.t_s - 0.99 <= 0.22 and "stale" in (first.fault or "")
        z_fault = log[i0][0]
        assert all(c.phase is ForcePhase.FAULT and c.fault == first.fault for _, c in log[i0:])
        assert not any(c.close_gripper for _, c in log)
        assert max(abs(z - z_fault) for z, _ in log[i0:]) < 0.005
        assert all(math.isfinite(c.thrust_n) for _, c in log)


class TestPayloadFeedForward:
    def _hold_error(self, feed_forward: bool) -> tuple[float, float]:
        plant = ForcePlant(UgGripper(), z0_m=1.0, vz0_m_s=0.0, ground_z_m=None, seed=5)
        plant.attach_payload(0.2)                            # lifted a 0.2 kg payload
        ctl = ForceController()
        weigher = PayloadWeigher(ctl.config.grasp_min_weight_n, ctl.config.weigh_time_s)
        weigher.start(0.0)
        mass = 0.0
        errs = []
        for k in range(800):
            t = 0.01 * k
            f = plant.load_cell_n()
            res = weigher.update(t, f)
            if feed_forward and res.verdict is GraspVerdict.HELD and ctl.mass.payload_mass_kg == 0.0:
                ctl.mass.set_payload(res.payload_mass_kg)
                mass = res.payload_mass_kg
            cmd = ctl.hold(t, 1.0, plant.z_m, plant.vz_m_s)
            plant.set_thrust(cmd.thrust_n)
            for _ in range(10):
                plant.step(0.001)
            if t >= 5.0:
                errs.append(abs(plant.z_m - 1.0))
        assert weigher.result.verdict is GraspVerdict.HELD
        assert weigher.result.mean_force_n == pytest.approx(-0.2 * 9.80665, abs=0.05)
        return sum(errs) / len(errs), mass

    def test_that_feed_forward_reduces_altitude_hold_error_after_lift(self) -> None:
        err_ff, mass = self._hold_error(True)
        err_plain, _ = self._hold_error(False)
        assert mass == pytest.approx(0.2, abs=0.01)
        assert err_ff < 0.25 * err_plain, f"with {err_ff:.4f} m vs without {err_plain:.4f} m"
