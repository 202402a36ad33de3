"""Sans-IO models of what a real PX4 vehicle knows (issue 12): EKF2-like estimate, thrust model, HTE,
the gripper's beta estimate. Configured by ``hil_sim.config.realism``; driven by (t, truth).

* :class:`EstimatorModel`: estimate = delayed truth + white noise + first-order Gauss-Markov bias
  (+ scheduled position resets with a reset counter), for position, velocity and attitude.
* :func:`thrust_fraction`: PX4's mixer inverts ``THR_MDL_FAC`` on the normalised thrust; the rotor's
  true curve ``(1-k) u + k u^2`` gives the delivered thrust fraction.
* :class:`HoverThrustEstimator`: PX4's ``ZeroOrderHoverThrustEkf`` (mc_hover_thrust_estimator), one
  state, measurement ``a_z = g (T / T_h - 1)``.
* :class:`GripperBetaEstimate`: the gripper controller's own first-order model of eq. (2), run from
  the valve command with its (wrong by a configured fraction) time constant.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aerocommon.types import Vec3
from hil_sim.px4.snapshot import VehicleSnapshot

if TYPE_CHECKING:
    from hil_sim.config.realism import EstimatorRealism, GripperRealism, PropulsionRealism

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


def _quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


class EstimatorModel:
    """EKF2 stand-in over truth snapshots (all in the simulator's world ENU; frames are the streams' job).

    Pure Python on the 100 Hz path (numpy only draws the normals, a block at a time): the realism
    must cost < 10 % of the real-time factor (benchmarks/sim_speed.py).
    """

    _BLOCK = 2048

    def __init__(self, cfg: EstimatorRealism, seed: int = 0) -> None:
        self.cfg = cfg
        self._rng = np.random.default_rng(seed + 104729)
        self._normals: list[list[float]] = []
        self._hist: deque[VehicleSnapshot] = deque()
        self._bias = [0.0] * 9  # position, velocity, attitude (small-angle, world axes)
        self._bias_std = [cfg.pos_bias_std_m] * 3 + [cfg.vel_bias_std_m_s] * 3 + [cfg.att_bias_std_rad] * 3
        self._noise_std = [cfg.pos_noise_std_m] * 3 + [cfg.vel_noise_std_m_s] * 3 + [cfg.att_noise_std_rad] * 3
        self._t_last: float | None = None
        self._dt_last = -1.0
        self._a = self._s = 0.0
        self._jump = [0.0, 0.0, 0.0]
        self._pending = sorted(cfg.resets, key=lambda r: r.t_s)
        self.reset_counter = 0

    def _draw(self) -> list[float]:
        if not self._normals:
            self._normals = self._rng.standard_normal((self._BLOCK, 18)).tolist()
        return self._normals.pop()

    def update(self, truth: VehicleSnapshot) -> VehicleSnapshot:
        """Feed the truth at ``truth.t_s``; return the estimate (stamped with the present time)."""
        c = self.cfg
        t = truth.t_s
        dt = 0.0 if self._t_last is None else max(0.0, t - self._t_last)
        self._t_last = t
        hist = self._hist
        hist.append(truth)
        while len(hist) > 1 and hist[1].t_s <= t - c.delay_s + 1e-9:
            hist.popleft()
        old = hist[0]
        n = self._draw()
        b = self._bias
        if dt > 0.0:
            if dt != self._dt_last:  # first-order Gauss-Markov: exact discretisation for this dt
                self._dt_last = dt
                self._a = math.exp(-dt / c.bias_tau_s)
                self._s = math.sqrt(1.0 - self._a * self._a)
            a, s, bs = self._a, self._s, self._bias_std
            for i in range(9):
                b[i] = a * b[i] + s * bs[i] * n[9 + i]
        while self._pending and self._pending[0].t_s <= t:
            jump = self._pending.pop(0).jump_m
            self._jump = [self._jump[i] + float(jump[i]) for i in range(3)]
            self.reset_counter = (self.reset_counter + 1) % 256
        ns, j = self._noise_std, self._jump
        p0, v0 = old.position_m, old.velocity_m_s
        pos: Vec3 = (p0[0] + b[0] + j[0] + ns[0] * n[0], p0[1] + b[1] + j[1] + ns[1] * n[1],
                     p0[2] + b[2] + j[2] + ns[2] * n[2])
        vel: Vec3 = (v0[0] + b[3] + ns[3] * n[3], v0[1] + b[4] + ns[4] * n[4], v0[2] + b[5] + ns[5] * n[5])
        ex, ey, ez = b[6] + ns[6] * n[6], b[7] + ns[7] * n[7], b[8] + ns[8] * n[8]
        if ex == 0.0 and ey == 0.0 and ez == 0.0:
            return VehicleSnapshot(t, pos, vel, old.q_wxyz, old.rates_flu_rad_s, old.yaw_enu_rad, old.tilt_rad,
                                   truth.landed)
        q = _quat_mul((1.0, 0.5 * ex, 0.5 * ey, 0.5 * ez), old.q_wxyz)
        nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        w, x, y, z = q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        return VehicleSnapshot(t, pos, vel, (w, x, y, z), old.rates_flu_rad_s, yaw, tilt, truth.landed)


class HoverThrustEstimator:
    """PX4's zero-order hover-thrust EKF (mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.cpp)."""

    def __init__(self, cfg: PropulsionRealism, g: float, tuned_hover: float = 0.5) -> None:
        self.cfg = cfg
        self.g = g
        self.hover_thrust = cfg.mpc_thr_hover_init if cfg.mpc_thr_hover_init is not None else tuned_hover
        self._var = cfg.hte_ht_err_init**2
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
