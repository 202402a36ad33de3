"""Issue 11 unit tests: the xy cascade (force-mode horizontal hold) and the load-cell tare."""

from __future__ import annotations

import math
import random

import pytest

from gcs.control import XyCascade, XyCascadeConfig
from gcs.force.tare import LoadCellTare

G0 = 9.80665


def _fly(ctl: XyCascade, disturbance: float, t_step: float, t_end: float, lag_s: float = 0.1,
         drag: float = 0.3) -> list[tuple[float, float, float, float]]:
    """Point mass under the cascade's tilt (first-order attitude lag, linear drag); a step force at t_step."""
    dt, x, y, vx, vy, ax_t, ay_t = 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    out = []
    t = 0.0
    yaw = 0.7  # a heading off the axes exercises the world -> heading rotation
    while t < t_end:
        cmd = ctl.step(t, (x, y), (vx, vy), yaw, position_ref_m=(0.0, 0.0))
        # thrust axis along (a, g): back to world acceleration
        fwd = G0 * math.tan(cmd.pitch_rad)
        left = -math.tan(cmd.roll_rad) * math.hypot(fwd, G0)
        ax = math.cos(yaw) * fwd - math.sin(yaw) * left
        ay = math.sin(yaw) * fwd + math.cos(yaw) * left
        ax_t += (ax - ax_t) * dt / lag_s
        ay_t += (ay - ay_t) * dt / lag_s
        d = disturbance if t >= t_step else 0.0
        vx += (ax_t + d - drag * vx) * dt
        vy += (ay_t + 0.5 * d - drag * vy) * dt
        x += vx * dt
        y += vy * dt
        t += dt
        tilt = math.acos(min(1.0, math.cos(cmd.roll_rad) * math.cos(cmd.pitch_rad)))
        out.append((t, x, y, tilt))
    return out


def test_that_the_xy_hold_rejects_a_step_wind_force() -> None:
    ctl = XyCascade(XyCascadeConfig())
    trace = _fly(ctl, disturbance=0.8, t_step=2.0, t_end=25.0)  # ~ 2 m/s wind on the hexacopter
    peak = max(math.hypot(x, y) for t, x, y, _ in trace if t > 2.0)
    final = [math.hypot(x, y) for t, x, y, _ in trace if t > 20.0]
    assert peak < 0.5          # held within the funnel while the integral learns the wind
    assert max(final) < 0.03   # and the integral brings it back: no steady offset
    assert 0.5 < math.hypot(*ctl.integral) < 1.2  # the integral carries the wind's 0.8 (+0.4) m/s^2


def test_that_in_contact_the_hold_keeps_its_wind_integral_and_pushes_at_most_the_contact_limit() -> None:
    # The membrane holds the vehicle on the payload while the estimate drifts 5 cm away from the hold
    # point: the push stays at the contact limit over the learnt wind, and the integral does not wind up.
    cfg = XyCascadeConfig()
    ctl = XyCascade(cfg)
    ctl.reset((0.3, -0.2))  # the wind learnt before the descent
    for k in range(2000):  # 20 s
        cmd = ctl.step(0.01 * k, (0.05, 0.0), (0.0, 0.0), 0.0, position_ref_m=(0.0, 0.0), in_contact=True)
    assert ctl.integral == [0.3, -0.2]
    push = (cmd.a_cmd_m_s2[0] - 0.3, cmd.a_cmd_m_s2[1] + 0.2)
    assert math.hypot(*push) == pytest.approx(cfg.contact_accel_max_m_s2)
    free = XyCascade(cfg)
    for k in range(2000):
        free_cmd = free.step(0.01 * k, (0.05, 0.0), (0.0, 0.0), 0.0, position_ref_m=(0.0, 0.0))
    assert abs(free_cmd.a_cmd_m_s2[0]) > 4.0 * cfg.contact_accel_max_m_s2  # free flight: the integral winds


def test_that_the_commanded_tilt_never_exceeds_the_limit() -> None:
    cfg = XyCascadeConfig(tilt_max_rad=0.2)
    ctl = XyCascade(cfg)
    for k in range(200):  # far off, diagonal, fast: the raw command would want ~45 deg
        cmd = ctl.step(0.01 * k, (-30.0, 25.0), (3.0, -3.0), 0.3, position_ref_m=(0.0, 0.0))
        tilt = math.acos(min(1.0, math.cos(cmd.roll_rad) * math.cos(cmd.pitch_rad)))
        assert tilt <= cfg.tilt_max_rad + 1e-9
        assert cmd.saturated
    assert ctl.integral == [0.0, 0.0]  # no wind-up while saturated
    assert cmd.thrust_scale == 1.0 / math.cos(tilt)  # vertical thrust component kept


def test_that_the_tare_hover_learns_the_bias_and_raises_the_threshold_to_the_noise() -> None:
    rng = random.Random(1)
    for bias in (0.5, -0.5):
        tare = LoadCellTare(hover_s=1.0, plausible_n=40.0, base_threshold_n=0.05)
        assert not tare.done and not tare.active
        tare.start(10.0)
        sent = 0
        t = 10.0
        while True:
            step = tare.update(t, bias + rng.gauss(0.0, 0.05))
            sent += step.send_tare
            if step.done:
                break
            t += 0.01
        assert sent == 1 and 10.99 <= t <= 11.02
        assert abs(tare.baseline_n - bias) < 0.03
        assert abs(tare.corrected(bias + 2.0) - 2.0) < 0.03
        assert 0.06 < tare.threshold_n < 0.12  # 5 sigma of the 0.05 s low-passed 0.05 N noise
        tare.request()
        assert not tare.done and not tare.active  # re-tare pending (after a release)


def test_that_an_impossible_reading_is_a_fault_with_a_reason() -> None:
    tare = LoadCellTare(hover_s=1.0, plausible_n=40.0, base_threshold_n=0.05)
    assert tare.implausible(2.0) is None
    assert "beyond the plausible" in (tare.implausible(-250.0) or "")
    assert "not finite" in (tare.implausible(math.inf) or "")
    assert tare.check(96.0) == (False, None)  # one impact spike: skipped, not a fault, not a contact
    assert tare.check(2.0) == (True, None)
    results = [tare.check(-250.0) for _ in range(5)]
    assert [use for use, _ in results] == [False] * 5
    assert results[-1][1] is not None and "5 samples in a row" in results[-1][1]


def test_that_a_gusty_force_on_target_on_average_counts_as_steady_and_an_offset_one_does_not() -> None:
    from gcs.force.grasp import WindowedSteadyDetector

    rng = random.Random(2)
    on, off = WindowedSteadyDetector(0.05, 0.25, 1.5), WindowedSteadyDetector(0.05, 0.25, 1.5)
    hits_on, hits_off = [], []
    for k in range(300):  # 3 s at 100 Hz: +-0.15 N of gusty error around 0 (on) and around 0.2 N (off)
        t = 0.01 * k
        gust = 0.15 * math.sin(2 * math.pi * 0.7 * t) + rng.gauss(0.0, 0.03)
        hits_on.append(on.update(t, gust))
        hits_off.append(off.update(t, 0.2 + gust))
    assert not any(hits_on[:140])  # never before a full window
    assert any(hits_on) and not any(hits_off)


def _approach_speed_after(hover_s: float, true_mass_kg: float) -> float:
    """1-D vehicle heavier than the controller's model: hover `hover_s` on the hold, then approach (free air)."""
    from gcs.force import ForceController

    fc = ForceController()
    dt, z, vz, t = 0.01, 0.5, 0.0, 0.0
    while t < hover_s:
        u = fc.hold(t, 0.5, z, vz).thrust_n
        vz += (u / true_mass_kg - G0) * dt
        z += vz * dt
        t += dt
    fc.reset(t)
    t_end = t + 3.0
    while t < t_end:
        u = fc.step(t, 0.0, z, vz).thrust_n
        vz += (u / true_mass_kg - G0) * dt
        z += vz * dt
        t += dt
    return -vz


def test_that_the_approach_after_a_hover_flies_its_speed_on_the_thrust_the_hover_took() -> None:
    # 40 g more than the model (or a wind's vertical load): (40)'s velocity law alone settles ~0.04 m/s fast
    assert _approach_speed_after(0.0, 1.88) > 0.13
    assert abs(_approach_speed_after(3.0, 1.88) - 0.1) < 0.005  # the hover's thrust carries the difference
    assert abs(_approach_speed_after(3.0, 1.84) - 0.1) < 0.005  # and a correct model stays as it was


def test_that_a_load_cell_stuck_beyond_plausible_in_contact_aborts_as_grasp_failed_naming_the_cell() -> None:
    from pathlib import Path

    from gcs.autopilot import FlightMode
    from gcs.mission import load_mission
    from gcs.planner.fsm import Phase
    from gcs.planner.observation import Observation, PreflightReport
    from gcs.planner.runner import MissionRunner

    mission = load_mission(Path(__file__).resolve().parent / "data" / "missions" / "e2e_short.yaml")
    r = MissionRunner(mission)
    r.preflight(PreflightReport(True, {"COM_OF_LOSS_T": 1.0, "MPC_THR_HOVER": 0.5}, 0, True), 0.0)
    r.fsm.phase, r.fsm.t_phase_s, r.zeta = Phase.CONTACT, 1.0, 1  # in contact, force mode
    r.fc.reset(1.0)
    for k in range(10):  # 100 Hz samples of a broken cell: 250 N (the plausible limit is 40 N)
        t = 1.0 + 0.01 * k
        r.step(Observation(t_s=t, position_m=(0.0, 0.0, 0.3), velocity_m_s=(0.0, 0.0, 0.0),
                           q_wxyz=(1.0, 0.0, 0.0, 0.0), yaw_rad=0.0, mode=FlightMode.EXTERNAL, armed=True,
                           gripper_state=0, force_n=250.0, force_t_s=t))
        if r.fsm.abort_kind is not None:
            break
    assert k == 4  # the first four are skipped as impact spikes, the fifth in a row is the fault
    assert r.fsm.abort_kind == "grasp_failed"
    reason = r.fsm.abort_reason or ""
    assert "phase contact" in reason and "load cell implausible" in reason and "250.00 N" in reason, reason


def _swing_after_a_hold_jump(slewed: bool) -> tuple[float, float]:
    """Force-mode hold of a point mass; the hold point jumps 0.35 m at t = 3 s (a look point given up for
    the payload): through LowLevel (slewed) or the bare cascade (the jump). Returns (overshoot past the
    new point [m], |v| when first within 2 cm of it [m/s])."""
    from gcs.autopilot import FlightMode
    from gcs.force import ForceController
    from gcs.mission.schema import Control
    from gcs.planner.low_level import LowLevel
    from gcs.planner.observation import Observation

    ll, fc, bare = LowLevel(Control()), ForceController(), XyCascade(XyCascadeConfig())
    dt, x, vx, ax_t, t = 0.01, -0.35, 0.0, 0.0, 0.0
    over, v_in = 0.0, math.nan
    while t < 10.0:
        hold = (-0.35, 0.0) if t < 3.0 else (0.0, 0.0)
        if slewed:
            ll.hold_xy = hold
            obs = Observation(t_s=t, position_m=(x, 0.0, 0.3), velocity_m_s=(vx, 0.0, 0.0),
                              q_wxyz=(1.0, 0.0, 0.0, 0.0), yaw_rad=0.0, mode=FlightMode.EXTERNAL, armed=True,
                              gripper_state=0, force_n=0.0, force_t_s=t)
            pitch = ll.force_setpoint(obs, fc, 18.0, 0.0).pitch_rad
        else:
            pitch = bare.step(t, (x, 0.0), (vx, 0.0), 0.0, position_ref_m=hold).pitch_rad
        ax_t += (G0 * math.tan(pitch) - ax_t) * dt / 0.1  # attitude lag
        vx += (ax_t - 0.3 * vx) * dt  # drag
        x += vx * dt
        t += dt
        if t > 3.0:
            over = max(over, x)
            if math.isnan(v_in) and abs(x) < 0.02:
                v_in = abs(vx)
    return over, v_in


def test_that_a_moved_hold_point_is_approached_at_the_slew_speed_not_swung_through() -> None:
    over_jump, v_jump = _swing_after_a_hold_jump(slewed=False)
    over, v_in = _swing_after_a_hold_jump(slewed=True)
    assert v_jump > 0.3 and over_jump > 0.02  # the stiff cascade crosses the payload at speed and swings past
    assert v_in < 0.1 and over < 0.01       # slewed and braked: it arrives slowly and stays within 1 cm


def test_that_a_slow_link_detunes_the_hover_so_gain_times_delay_stays_put() -> None:
    """Issue 27: over a 40 + 40 ms link the hover's cascade, tuned for a GCS beside the vehicle, went into
    a +-15 cm limit cycle (campaign seed 1020); its gains shrink with the round trip, never grow."""
    from gcs.mission.schema import Control
    from gcs.planner.low_level import LowLevel

    ll = LowLevel(Control())
    k0 = ll.xy.config
    ll.set_loop_delay(0.005)  # faster than the tuning: unchanged
    assert ll.xy.config.k_p_vel == k0.k_p_vel
    ll.set_loop_delay(0.08)
    f = ll.xy.config.k_p_vel / k0.k_p_vel
    assert abs(f - 0.16 / 0.23) < 1e-9
    assert abs(ll.xy.config.k_p_pos / k0.k_p_pos - f) < 1e-9
    assert abs(ll.xy.config.k_i_vel / k0.k_i_vel - f * f) < 1e-9
    assert ll.xy.config.tilt_max_rad == k0.tilt_max_rad  # limits are the airframe's, not the link's
