"""Force tracker (41) with anti-windup, and the contact-stiffness estimate used to schedule it.

(41) in penetration coordinates (x = depth below the contact point, down positive):
    x_r = k_p e_f + w_ef,   dw_ef/dt = k_i e_f,   e_f = f_nominal - f_m.
The altitude reference is z_r = z_contact - x_r (ENU).
"""

from __future__ import annotations

import math

__all__ = ["ForceTracker", "StiffnessEstimator"]


class ForceTracker:
    """PI force-to-penetration law (41) with conditional-integration anti-windup.

    The integrator stops when the output is clamped to [x_min, x_max] and the error pushes further,
    or when the caller reports that the thrust is saturated in the direction the error asks for.
    Changing ``gain_scale`` is bumpless (the integrator absorbs the jump of the P part).
    """

    def __init__(self, k_p: float, k_i: float, x_min_m: float, x_max_m: float) -> None:
        self.k_p, self.k_i = k_p, k_i
        self.x_min_m, self.x_max_m = x_min_m, x_max_m
        self.w_m = 0.0
        self._scale = 1.0
        self.x_ref_m = 0.0
        self.clamped = 0

    def reset(self, w_m: float = 0.0) -> None:
        self.w_m = min(max(w_m, self.x_min_m), self.x_max_m)
        self._scale = 1.0

    def step(self, dt_s: float, e_f_n: float, gain_scale: float = 1.0, thrust_saturated: int = 0) -> float:
        """Advance by ``dt_s`` with force error ``e_f_n`` [N]; returns x_r [m] (down from contact).

        Args:
            gain_scale: multiplies k_p and k_i (stiffness scheduling), in (0, 1].
            thrust_saturated: +1 when u_T is at its maximum (vehicle cannot go up faster), -1 at its
                minimum (cannot go down faster), 0 otherwise.
        """
        if gain_scale != self._scale:
            self.w_m += self.k_p * (self._scale - gain_scale) * e_f_n
            self._scale = gain_scale
        kp, ki = self.k_p * gain_scale, self.k_i * gain_scale
        x_unclamped = kp * e_f_n + self.w_m
        # e_f > 0 asks to go deeper (down): blocked by x_max or by thrust at its minimum.
        pushing_down = e_f_n > 0.0
        blocked = ((pushing_down and (x_unclamped >= self.x_max_m or thrust_saturated < 0))
                   or (not pushing_down and (x_unclamped <= self.x_min_m or thrust_saturated > 0)))
        if not blocked:
            self.w_m += ki * e_f_n * dt_s
        self.w_m = min(max(self.w_m, self.x_min_m), self.x_max_m)
        x = kp * e_f_n + self.w_m
        self.clamped = 1 if x > self.x_max_m else (-1 if x < self.x_min_m else 0)
        self.x_ref_m = min(max(x, self.x_min_m), self.x_max_m)
        return self.x_ref_m


class StiffnessEstimator:
    """Contact stiffness dF/dx [N/m] from load-cell force and penetration, by windowed regression.

    Over a sliding window of samples, k = cov(x, f) / var(x), with a regulariser that keeps the
    previous estimate when the vehicle barely moves (var(x) tiny), so noise alone cannot move it.
    """

    def __init__(self, window: int = 20, k_init_n_m: float = 190.0, motion_floor_m: float = 2e-4,
                 k_min_n_m: float = 20.0, k_max_n_m: float = 2e5) -> None:
        self.window = window
        self.k_n_m = k_init_n_m
        self.motion_floor_m = motion_floor_m
        self.k_min_n_m, self.k_max_n_m = k_min_n_m, k_max_n_m
        self._xs: list[float] = []
        self._fs: list[float] = []

    def reset(self, k_n_m: float) -> None:
        self.k_n_m = k_n_m
        self._xs.clear()
        self._fs.clear()

    def update(self, x_m: float, f_n: float) -> float:
        if not (math.isfinite(x_m) and math.isfinite(f_n)):
            return self.k_n_m
        self._xs.append(x_m)
        self._fs.append(f_n)
        if len(self._xs) > self.window:
            self._xs.pop(0)
            self._fs.pop(0)
        n = len(self._xs)
        if n < self.window:
            return self.k_n_m
        mx = sum(self._xs) / n
        mf = sum(self._fs) / n
        sxx = sum((x - mx) ** 2 for x in self._xs)
        sxf = sum((x - mx) * (f - mf) for x, f in zip(self._xs, self._fs, strict=True))
        lam = n * self.motion_floor_m**2          # prior weight: as if the vehicle moved motion_floor_m
        k = (sxf + lam * self.k_n_m) / (sxx + lam)
        self.k_n_m = min(max(k, self.k_min_n_m), self.k_max_n_m)
        return self.k_n_m
