"""The estimate as force mode and the descent's decisions use it (gcs/planner/phases/descend.py, force_mode.py).

PX4's estimate is noisy per sample (`sim.realism` px4: EKF2 ~2 cm white noise): decisions near the
payload and the force controller fly on these filtered values, never on one raw sample.
"""

from __future__ import annotations

import dataclasses
import math

from gcs.planner.observation import Observation

__all__ = ["EstimateLowPass", "xy_low_passed"]

_LP_TAU_S = 0.25  # low-pass of the estimate for the descent's decisions (EKF2 output noise ~2 cm/sample)
_CF_TAU_S = 0.5  # complementary filter z <- integral of vz, corrected by z over this time [s]
_VZ_TAU_S = 0.04  # low-pass of vz fed to the SMC (40) [s]


class EstimateLowPass:
    """The estimate as force mode uses it (PX4's estimate is noisy per sample: `sim.realism` px4).

    ``position_m``/``velocity_xy_m_s``: first-order low-pass, for decisions near the payload (centred?
    missed?) that must not fire on one noisy sample. ``z_m``/``vz_m_s``: what the SMC (40) and the
    force tracker (41) fly on: a complementary filter (vz integrated, z corrects it over `_CF_TAU_S`)
    and a short vz low-pass; 2 cm of white altitude noise would otherwise be ~4 N of jitter at the
    membrane's ~190 N/m and the steady-state test before CLOSE would never hold.
    """

    def __init__(self, tau_s: float = _LP_TAU_S) -> None:
        self.tau_s = tau_s
        self.t_s: float | None = None
        self.position_m = (math.nan, math.nan, math.nan)
        self.velocity_xy_m_s = (math.nan, math.nan)
        self.z_m = math.nan
        self.vz_m_s = math.nan

    def update(self, obs: Observation) -> None:
        """Feed the tick's observation (a second call at the same time is a no-op)."""
        p, v = obs.position_m, obs.velocity_m_s
        dt = math.inf if self.t_s is None else obs.t_s - self.t_s
        if not (math.isfinite(p[2]) and math.isfinite(v[2])):
            return
        if dt > 0.5:  # first sample or a gap: restart from this one
            self.position_m, self.velocity_xy_m_s = (p[0], p[1], p[2]), (v[0], v[1])
            self.z_m, self.vz_m_s = p[2], v[2]
        elif dt > 0.0:
            a = 1.0 - math.exp(-dt / self.tau_s)
            q = self.position_m
            self.position_m = (q[0] + a * (p[0] - q[0]), q[1] + a * (p[1] - q[1]), q[2] + a * (p[2] - q[2]))
            w = self.velocity_xy_m_s
            self.velocity_xy_m_s = (w[0] + a * (v[0] - w[0]), w[1] + a * (v[1] - w[1]))
            z_pred = self.z_m + v[2] * dt  # predict with vz, then correct with z
            self.z_m = z_pred + min(dt / _CF_TAU_S, 1.0) * (p[2] - z_pred)
            self.vz_m_s += (1.0 - math.exp(-dt / _VZ_TAU_S)) * (v[2] - self.vz_m_s)
        else:
            return
        self.t_s = obs.t_s


def xy_low_passed(obs: Observation, lp: EstimateLowPass) -> Observation:
    """The observation with the low-passed xy position (the xy hold near the payload: EKF2's ~2 cm
    white noise per sample would make the stiff cascade wander by as much)."""
    p = lp.position_m
    if not (math.isfinite(p[0]) and math.isfinite(p[1])):
        return obs
    return dataclasses.replace(obs, position_m=(p[0], p[1], obs.position_m[2]))
