"""The hover's margin beside an obstacle grows with the measured sway (issue 27 item 3)."""

from __future__ import annotations

import math

import numpy as np

from gcs.planner.sway import MAX_SHIFT_M, OFF_CENTRE_OK_M, SWAY_SIGMAS, SwayMeter, hover_hold, slewed


def _pillar(cx: float, cy: float, r: float, hull: float = 0.35):
    """Hull clearance to a round obstacle (what `FlightSite.clearance_at` gives for a circle)."""
    return lambda p: math.hypot(p[0] - cx, p[1] - cy) - r - hull


class TestSwayMeter:
    def test_that_the_rms_of_a_sinusoidal_sway_is_its_amplitude_over_root_two(self) -> None:
        m = SwayMeter(window_s=3.0)
        for k in range(400):  # 4 s at 100 Hz of a 5 cm, 1 Hz sway about a 3 cm offset (not sway)
            t = k * 0.01
            m.add(t, (0.03 + 0.05 * math.sin(2 * math.pi * t), 0.0))
        rms = m.rms(3.99)
        assert rms is not None and abs(rms - 0.05 / math.sqrt(2)) < 0.002

    def test_that_it_says_nothing_before_half_a_window_and_forgets_what_left_it(self) -> None:
        m = SwayMeter(window_s=2.0)
        m.add(0.0, (0.3, 0.0))
        assert m.rms(0.5) is None
        for k in range(1, 400):
            m.add(k * 0.01, (0.01 * (-1) ** k, 0.0))
        rms = m.rms(3.99)
        assert rms is not None and abs(rms - 0.01) < 1e-3  # the 0.3 m sample is older than the window
        m.reset()
        assert m.rms(3.99) is None


class TestClosedLoop:
    def test_that_the_moving_hold_point_does_not_feed_its_own_margin(self) -> None:
        """A vehicle lagging a hold point that moves with the margin: the shift settles at what the
        sway asks for (a measured error that included the move ran away to 10^11 m, campaign seed 1005)."""
        clear = _pillar(0.0, 0.0, 0.3)
        target = (0.72, 0.0)  # 0.07 m of hull clearance
        rng = np.random.default_rng(3)
        meter, hold, pos, gust = SwayMeter(), None, np.array(target), np.zeros(2)
        shifts = []
        for k in range(3000):  # 30 s at 100 Hz
            t = k * 0.01
            hh = hover_hold(target, clear, meter.rms(t))
            hold = slewed(hold, hh.xy, 0.01)
            gust = 0.98 * gust + 0.02 * rng.normal(0.0, 0.6, 2)  # ~3 cm of sway
            pos = pos + 0.01 * 2.5 * (np.asarray(hold) - pos) + 0.01 * gust
            meter.add(t, (pos[0] - hold[0], pos[1] - hold[1]))
            shifts.append(math.dist(hold, target))
        rms = meter.rms(30.0)
        assert rms is not None and 0.005 < rms < 0.06
        expected = max(SWAY_SIGMAS * rms - 0.07, 0.0)
        assert abs(shifts[-1] - expected) < 0.03 and max(shifts) <= MAX_SHIFT_M + 1e-9


class TestHoverHold:
    def test_that_in_the_open_the_hold_point_is_the_payload(self) -> None:
        h = hover_hold((1.0, 2.0), lambda p: math.inf, 0.2)
        assert h.xy == (1.0, 2.0) and h.shift_m == 0.0 and h.descent_ok

    def test_that_beside_a_pillar_the_hold_point_moves_away_by_the_shortfall(self) -> None:
        clear = _pillar(0.0, 0.0, 0.3)
        target = (0.70, 0.0)  # 0.05 m of hull clearance
        calm = hover_hold(target, clear, 0.01)  # 3 cm of margin asked: kept
        assert calm.xy == target and calm.descent_ok
        windy = hover_hold(target, clear, 0.03)  # 9 cm asked, 5 cm there
        assert abs(windy.need_m - SWAY_SIGMAS * 0.03) < 1e-12
        assert abs(windy.shift_m - 0.04) < 1e-9 and not windy.descent_ok
        assert abs(windy.xy[0] - 0.74) < 1e-6 and abs(windy.xy[1]) < 1e-6  # straight away from the pillar
        assert clear(windy.xy) >= windy.need_m - 1e-6  # the margin is kept at the new hold point

    def test_that_a_small_shortfall_still_allows_the_descent_off_centre(self) -> None:
        h = hover_hold((0.70, 0.0), _pillar(0.0, 0.0, 0.3), (0.05 + 0.9 * OFF_CENTRE_OK_M) / SWAY_SIGMAS)
        assert h.descent_ok and abs(h.shift_m - 0.9 * OFF_CENTRE_OK_M) < 1e-9

    def test_that_the_margin_is_kept_for_any_direction_to_the_obstacle(self) -> None:
        rng = np.random.default_rng(7)
        for _ in range(50):
            a = rng.uniform(-math.pi, math.pi)
            cx, cy = rng.uniform(-5, 5, 2)
            clear = _pillar(cx, cy, 0.3)
            r = 0.65 + rng.uniform(0.0, 0.1)  # just outside the hull's limit (0.3 + 0.35)
            target = (cx + math.cos(a) * r, cy + math.sin(a) * r)
            h = hover_hold(target, clear, rng.uniform(0.0, 0.05))
            assert clear(h.xy) >= h.need_m - 1e-4


class TestEngageWindow:
    def test_that_the_window_widens_from_2_to_3_cm_after_the_centring_wait_and_no_further(self) -> None:
        from gcs.planner.phases.descend import engage_window_m

        assert engage_window_m(0.0) == 0.02 and engage_window_m(10.0) == 0.02
        assert abs(engage_window_m(15.0) - 0.025) < 1e-12
        assert engage_window_m(20.0) == 0.03 and engage_window_m(300.0) == 0.03
