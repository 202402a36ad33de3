"""Sans-IO models of what a real PX4 vehicle knows (issue 12): EKF2-like estimate, thrust model, HTE,
the gripper's beta estimate. Configured by ``hil_sim.config.realism``; driven by (t, truth).

* :class:`EstimatorModel` (:mod:`hil_sim.px4.ekf_model`, re-exported): EKF2's errors as the error state of
  one position-aided inertial filter (+ scheduled position resets with a reset counter).
* :func:`thrust_fraction`: PX4's mixer inverts ``THR_MDL_FAC`` on the normalised thrust; the rotor's
  true curve ``(1-k) u + k u^2`` gives the delivered thrust fraction.
* :class:`HoverThrustEstimator`: PX4's ``ZeroOrderHoverThrustEkf`` (mc_hover_thrust_estimator), one
  state, measurement ``a_z = g (T / T_h - 1)``.
* :class:`GripperBetaEstimate`: the gripper controller's own first-order model of eq. (2), run from
  the valve command with its (wrong by a configured fraction) time constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hil_sim.px4.ekf_model import EstimatorModel

if TYPE_CHECKING:
    from hil_sim.config.realism import GripperRealism, PropulsionRealism

__all__ = ["EstimatorModel", "GripperBetaEstimate", "HoverThrustEstimator", "hover_thrust_for", "mixer_command",
           "thrust_fraction"]


def mixer_command(thrust_norm: float, thr_mdl_fac: float) -> float:
    """PX4's thrust model inverse: motor command u with ``f u^2 + (1-f) u = thrust_norm``."""
    t = min(1.0, max(0.0, thrust_norm))
    f = thr_mdl_fac
    if f <= 1e-9:
        return t
    b = 1.0 - f
    return (-b + math.sqrt(b * b + 4.0 * f * t)) / (2.0 * f)


def thrust_fraction(thrust_norm: float, thr_mdl_fac: float, rotor_curve_factor: float) -> float:
    """Delivered thrust / max thrust for a normalised thrust setpoint (1 = linear when both agree)."""
    u = mixer_command(thrust_norm, thr_mdl_fac)
    k = rotor_curve_factor
    return (1.0 - k) * u + k * u * u


class HoverThrustEstimator:
    """PX4's zero-order hover-thrust EKF (mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.cpp)."""

    def __init__(self, cfg: PropulsionRealism, g: float, tuned_hover: float = 0.5) -> None:
        self.cfg = cfg
        self.g = g
        self.hover_thrust = cfg.mpc_thr_hover_init if cfg.mpc_thr_hover_init is not None else tuned_hover
        self._var = cfg.hte_ht_err_init**2
        self.valid = False

    def reset(self, hover_thrust: float) -> None:
        """Restart from ``hover_thrust`` (the parameter) with the initial uncertainty."""
        self.hover_thrust = hover_thrust
        self._var = self.cfg.hte_ht_err_init**2
        self.valid = False

    def update(self, dt: float, thrust_norm: float, acc_up_m_s2: float, vz_m_s: float, in_air: bool) -> float:
        """One step: predict (random walk), then fuse ``a_z = g (T / T_h - 1)`` if in air and slow."""
        c = self.cfg
        if dt <= 0.0:
            return self.hover_thrust
        self._var += c.hte_ht_noise**2 * dt  # random walk of HTE_HT_NOISE per sqrt(s)
        if not in_air or abs(vz_m_s) > c.hte_vz_thr_m_s or thrust_norm <= 0.05:
            return self.hover_thrust
        th = self.hover_thrust
        pred = self.g * (thrust_norm / th - 1.0)
        h = -self.g * thrust_norm / (th * th)
        r = c.hte_acc_noise_std_m_s2**2
        s = h * self._var * h + r
        innov = acc_up_m_s2 - pred
        if innov * innov / s > c.hte_acc_gate**2:
            return th  # PX4 rejects the sample (and would inflate its noise estimate)
        k = self._var * h / s
        self.hover_thrust = min(0.9, max(0.1, th + k * innov))
        self._var = max(1e-8, (1.0 - k * h) * self._var)
        self.valid = math.sqrt(self._var) < 0.05
        return self.hover_thrust

    @property
    def std(self) -> float:
        return math.sqrt(self._var)


@dataclass(slots=True)
class GripperBetaEstimate:
    """The gripper controller's model of eq. (2): beta -> 0 on CLOSE, -> 1 on OPEN with its own tau."""

    tau_s: float
    beta: float = 1.0

    @classmethod
    def of(cls, cfg: GripperRealism, true_tau_s: float, initial_beta: float) -> GripperBetaEstimate:
        return cls(true_tau_s * (1.0 + cfg.tau_error_fraction), initial_beta)

    def step(self, dt_s: float, close_commanded: bool) -> float:
        target = 0.0 if close_commanded else 1.0
        self.beta = target + (self.beta - target) * math.exp(-max(0.0, dt_s) / self.tau_s)
        return self.beta


def hover_thrust_for(weight_fraction: float, thr_mdl_fac: float, rotor_curve_factor: float) -> float:
    """The normalised thrust that delivers ``weight_fraction`` of max thrust (the TRUE hover thrust)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):  # bisection: thrust_fraction is monotonic in [0, 1]
        mid = 0.5 * (lo + hi)
        if thrust_fraction(mid, thr_mdl_fac, rotor_curve_factor) < weight_fraction:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
