"""The descent's filtered estimate (gcs.planner.estimate_filter.EstimateLowPass): what force mode flies on
when PX4's position estimate is noisy per sample (sim.realism px4: 2 cm, 3 cm/s white)."""

from __future__ import annotations

import math
import random
import statistics

from gcs.planner.estimate_filter import EstimateLowPass
from gcs.planner.observation import Observation


def _obs(t: float, z: float, vz: float, x: float = 0.0) -> Observation:
    return Observation(t_s=t, position_m=(x, 0.0, z), velocity_m_s=(0.0, 0.0, vz), q_wxyz=(1.0, 0.0, 0.0, 0.0),
                       yaw_rad=0.0)


def _fly(lp: EstimateLowPass, n: int, z_of_t, vz_true: float, pos_std: float, vel_std: float,
         rng: random.Random) -> list[tuple[float, float, float]]:
    """(true z, filtered z, filtered vz) per 100 Hz tick."""
    out = []
    for k in range(n):
        t = 0.01 * k
        z = z_of_t(t)
        lp.update(_obs(t, z + rng.gauss(0.0, pos_std), vz_true + rng.gauss(0.0, vel_std),
                       x=rng.gauss(0.0, pos_std)))
        out.append((z, lp.z_m, lp.vz_m_s))
    return out


class TestEstimateLowPass:
    def test_that_the_altitude_noise_drops_tenfold_and_a_descent_is_tracked_without_lag(self) -> None:
        rng = random.Random(1)
        lp = EstimateLowPass()
        # descent at 0.1 m/s (force mode's approach speed) with PX4-like white noise
        rows = _fly(lp, 1000, lambda t: 0.3 - 0.1 * t, -0.1, 0.02, 0.03, rng)[200:]
        err = [zf - z for z, zf, _ in rows]
        assert abs(statistics.mean(err)) < 0.003  # complementary: no lag on a ramp
        assert statistics.pstdev(err) < 0.004  # raw: 0.02
        assert statistics.pstdev([vf + 0.1 for _, _, vf in rows]) < 0.015  # raw: 0.03

    def test_that_a_noise_free_estimate_passes_unchanged(self) -> None:
        lp = EstimateLowPass()
        rows = _fly(lp, 300, lambda t: 0.5 - 0.2 * t, -0.2, 0.0, 0.0, random.Random(0))
        assert max(abs(zf - z) for z, zf, _ in rows) < 1e-3  # the ideal preset flies as before
        assert max(abs(vf + 0.2) for _, _, vf in rows) < 1e-9

    def test_that_the_xy_low_pass_settles_on_the_mean_and_a_gap_restarts_it(self) -> None:
        lp = EstimateLowPass()
        rng = random.Random(2)
        xs = []
        for k in range(500):
            lp.update(_obs(0.01 * k, 0.3, 0.0, x=0.05 + rng.gauss(0.0, 0.02)))
            xs.append(lp.position_m[0])
        assert statistics.pstdev(xs[100:]) < 0.005  # a single noisy sample cannot say "centred"
        assert abs(statistics.mean(xs[100:]) - 0.05) < 0.005
        lp.update(_obs(10.0, 1.0, 0.0, x=2.0))  # 5 s later: starts from the new sample
        assert lp.position_m[0] == 2.0 and lp.z_m == 1.0
        lp.update(_obs(10.0, 5.0, 0.0, x=5.0))  # the same tick again: no-op
        assert lp.z_m == 1.0 and math.isfinite(lp.vz_m_s)
