"""EKF2 stand-in (issue 24): the estimate's errors are the error state of one filter, not independent noises.

Per axis of the world ENU frame the model integrates the error dynamics of a position-aided
inertial filter (EKF2 with GPS or vision/RTK position fusion)::

    innovation  i   = e_p - (m + n)          m: the aiding sensor's slow error (Gauss-Markov),
    e_p'            = e_v - k1 i             n: its white noise (fused at _FUSION_HZ)
    e_v'            = b_a - k2 i             b_a: the unestimated accelerometer bias (Gauss-Markov)

with ``k1 = 2 zeta w``, ``k2 = w^2`` (``w = cfg.correction_bandwidth_rad_s``, ``zeta = 0.7``): the
steady-state Kalman gains of a second-order position/velocity filter. So a velocity error integrates
into a position error and the position fusion pulls both back; the position error's stationary std
is ~``pos_bias_std_m`` (the sensor's, for correlation times >> 1/w), the accelerometer bias's std is
chosen so its steady velocity error is ``vel_bias_std_m_s`` (``e_v = 2 zeta b_a / w``). EKF2's output
predictor runs at IMU time, so the estimate has no lag by default (``delay_s`` lags the output on
purpose, for fault tests). Velocity noise (vibration through the output predictor, first order with
EKF2_TAU_VEL = 0.25 s) and the attitude error (Gauss-Markov + white) are added on the output. Scheduled resets jump the position estimate
and count in the reset counter, as EKF2's ``pos_reset_counter``.
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from aerocommon.types import Vec3
from hil_sim.px4.snapshot import VehicleSnapshot

if TYPE_CHECKING:
    from hil_sim.config.realism import EstimatorRealism

__all__ = ["EstimatorModel"]

_ZETA = 0.7
_TAU_VEL_S = 0.25  # EKF2_TAU_VEL: the output predictor's velocity smoothing (its noise is not white at IMU rate)
_FUSION_HZ = 10.0  # aiding-sensor fusion rate the white measurement noise is scaled to (GPS 5-10 Hz, vision 30)


def _quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


class EstimatorModel:
    """EKF2 stand-in over truth snapshots (world ENU; frames are the streams' job). See the module docstring.

    Pure Python on the control-rate path (numpy only draws the normals, a block at a time).
    """

    _BLOCK = 2048

    def __init__(self, cfg: EstimatorRealism, seed: int = 0) -> None:
        self.cfg = cfg
        self._rng = np.random.default_rng(seed + 104729)
        self._normals: list[list[float]] = []
        self._hist: deque[VehicleSnapshot] = deque()
        w = cfg.correction_bandwidth_rad_s
        self._k1, self._k2 = 2.0 * _ZETA * w, w * w
        self._e_p = [0.0, 0.0, 0.0]
        self._e_v = [0.0, 0.0, 0.0]
        self._m = [0.0, 0.0, 0.0]  # aiding sensor's slow error
        self._b_a = [0.0, 0.0, 0.0]  # accelerometer bias not (yet) estimated
        self._b_att = [0.0, 0.0, 0.0]
        self._n_v = [0.0, 0.0, 0.0]  # output velocity noise (first order, EKF2_TAU_VEL)
        self._coef = (0.0,) * 7
        self.innovation_m = [0.0, 0.0, 0.0]  # last position innovation per axis (ESTIMATOR_STATUS' test ratios)
        self._acc_bias_std = cfg.vel_bias_std_m_s * w / (2.0 * _ZETA)
        self._t_last: float | None = None
        self._dt_last = -1.0
        self._jump = [0.0, 0.0, 0.0]
        self._pending = sorted(cfg.resets, key=lambda r: r.t_s)
        self.reset_counter = 0

    @property
    def acceleration_error_m_s2(self) -> Vec3:
        """The estimate's acceleration error (the unestimated accelerometer bias), ENU."""
        b = self._b_a
        return (b[0], b[1], b[2])

    @property
    def position_error_m(self) -> Vec3:
        """The filter's position error now (without scheduled reset jumps), ENU."""
        e = self._e_p
        return (e[0], e[1], e[2])

    @property
    def position_std_m(self) -> tuple[float, float]:
        """(horizontal, vertical) 1-sigma accuracy the filter would report (its sensor's errors)."""
        c = self.cfg
        sd = (c.pos_bias_std_m**2 + c.pos_noise_std_m**2) ** 0.5
        return sd * 2**0.5, sd

    def _draw(self) -> list[float]:
        if not self._normals:
            self._normals = self._rng.standard_normal((self._BLOCK, 18)).tolist()
        return self._normals.pop()

    def _propagate(self, dt: float, n: list[float]) -> None:
        c = self.cfg
        if dt != self._dt_last:  # Gauss-Markov processes: exact discretisation for this dt (cached)
            self._dt_last = dt
            a = math.exp(-dt / c.bias_tau_s)
            s = math.sqrt(1.0 - a * a)
            av = math.exp(-dt / _TAU_VEL_S)
            self._coef = (a, s * c.pos_bias_std_m, s * self._acc_bias_std, s * c.att_bias_std_rad,
                          c.pos_noise_std_m / math.sqrt(_FUSION_HZ * dt),  # same low-frequency PSD as 10 Hz fixes
                          av, math.sqrt(1.0 - av * av) * c.vel_noise_std_m_s)
        a, sm, sa, sb, meas, av, sv = self._coef
        k1, k2 = self._k1, self._k2
        e_p, e_v, m, b_a, b_att, nv, inn = self._e_p, self._e_v, self._m, self._b_a, self._b_att, self._n_v, \
            self.innovation_m
        for i in range(3):
            m[i] = a * m[i] + sm * n[i]
            b_a[i] = a * b_a[i] + sa * n[3 + i]
            b_att[i] = a * b_att[i] + sb * n[6 + i]
            innov = e_p[i] - m[i] - meas * n[9 + i]
            # the innovation one 10 Hz fix would show (ESTIMATOR_STATUS' test ratio): its noise is the sensor's,
            # not the per-step white noise scaled up to the fusion rate's PSD above
            inn[i] = e_p[i] - m[i] - c.pos_noise_std_m * n[9 + i]
            e_v[i] += (b_a[i] - k2 * innov) * dt  # semi-implicit Euler: stable for w dt << 1
            e_p[i] += (e_v[i] - k1 * innov) * dt
            nv[i] = av * nv[i] + sv * n[12 + i]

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
        if dt > 0.0:
            self._propagate(dt, n)
        while self._pending and self._pending[0].t_s <= t:
            jump = self._pending.pop(0).jump_m
            self._jump = [self._jump[i] + float(jump[i]) for i in range(3)]
            self.reset_counter = (self.reset_counter + 1) % 256
        ep, ev, j, nv = self._e_p, self._e_v, self._jump, self._n_v
        p0, v0 = old.position_m, old.velocity_m_s
        pos: Vec3 = (p0[0] + ep[0] + j[0], p0[1] + ep[1] + j[1], p0[2] + ep[2] + j[2])
        vel: Vec3 = (v0[0] + ev[0] + nv[0], v0[1] + ev[1] + nv[1], v0[2] + ev[2] + nv[2])
        an, ba = c.att_noise_std_rad, self._b_att
        ex, ey, ez = ba[0] + an * n[15], ba[1] + an * n[16], ba[2] + an * n[17]
        if ex == 0.0 and ey == 0.0 and ez == 0.0:
            return VehicleSnapshot(t, pos, vel, old.q_wxyz, old.rates_flu_rad_s, old.yaw_enu_rad, old.tilt_rad,
                                   truth.landed)
        q = _quat_mul((1.0, 0.5 * ex, 0.5 * ey, 0.5 * ez), old.q_wxyz)
        nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        w, x, y, z = q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        return VehicleSnapshot(t, pos, vel, (w, x, y, z), old.rates_flu_rad_s, yaw, tilt, truth.landed)
