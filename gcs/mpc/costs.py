"""Cost terms of the paper's OCP, one function per equation.

Every function takes CasADi SX expressions (or plain floats / DM, so tests can check hand-computed
values) and returns an expression. Vectors are CasADi column vectors or anything `cs.vertcat`
accepts. World frame ENU, body FLU, camera optical (x right, y down, z forward).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .config import PerceptionWeights, RepulsionWeights, TrackingWeights

__all__ = [
    "camera_point",
    "effort_cost",
    "ellipse_value",
    "grasp_cost",
    "image_point",
    "margin_repulsion",
    "perception_cost",
    "pulse",
    "repulsion_cost",
    "sigmoid",
    "speed_reference",
    "tracking_cost",
]

Expr = cs.SX | cs.DM | float  # a scalar: symbolic in the OCP, numeric in tests
Vector = cs.SX | cs.DM  # a column vector, indexed by component


class GraspGains(Protocol):
    """The gains grasp_cost reads: GraspWeights, or the OCP's view with k_s5 resolved once."""

    @property
    def k_g1(self) -> float: ...
    @property
    def k_g2(self) -> float: ...
    @property
    def k_g3(self) -> float: ...
    @property
    def k_s4(self) -> float: ...
    @property
    def k_g4(self) -> float: ...
    @property
    def k_s5(self) -> float: ...
    @property
    def k_g5(self) -> float: ...


def sigmoid(x: Expr, x0: Expr, k_s: float, k_g: float) -> Expr:
    """(10): k_g / (1 + exp(-k_s (x - x0))), written as k_g (1 + tanh(k_s (x - x0) / 2)) / 2.

    Same value; the tanh form cannot overflow and keeps finite gradients far from x0.
    """
    return k_g * 0.5 * (1.0 + cs.tanh(0.5 * k_s * (x - x0)))


def pulse(x: Expr, k_s: float, k_g: float) -> Expr:
    """(11): 4 k_g sigma(x, 0, k_s, 1) (1 - sigma(x, 0, k_s, 1)) = k_g sech^2(k_s x / 2).

    Written as k_g (1 - tanh^2): cosh overflows beyond |k_s x / 2| ~ 710 and its gradient turns NaN.
    """
    th = cs.tanh(0.5 * k_s * x)
    return k_g * (1.0 - th * th)


def camera_point(
    p_w: Vector, yaw_rad: Expr, p_vis_w: Vector, r_bc: NDArray[np.float64], t_bc: NDArray[np.float64]
) -> Vector:
    """C_p_vis = (W_T_B B_T_C)^-1 W_p_vis, with W_T_B the yaw-only pose (roll, pitch ignored)."""
    d = cs.vertcat(p_vis_w[0] - p_w[0], p_vis_w[1] - p_w[1], p_vis_w[2] - p_w[2])
    c, s = cs.cos(yaw_rad), cs.sin(yaw_rad)
    # R_z(psi)^T d: world offset in the body frame.
    d_b = cs.vertcat(c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    rel = d_b - cs.DM(t_bc)
    return cs.mtimes(cs.DM(r_bc).T, rel)


def image_point(p_c: Vector, sp_k_s: float, sp_k_g: float) -> tuple[Expr, Expr]:
    """(13): s = (x/z*, y/z*), z* = z + pulse(z, k_s, k_g): z* -> k_g as z -> 0 (13b)."""
    inv_z = 1.0 / (p_c[2] + pulse(p_c[2], sp_k_s, sp_k_g))  # one division for both coordinates
    return p_c[0] * inv_z, p_c[1] * inv_z


def perception_cost(p_c: Vector, c_lock: Expr, w: PerceptionWeights, half_tan_h: float, half_tan_v: float) -> Expr:
    """(14)-(18): J_P = k_P c_lock c_p for the target at camera-frame point p_c.

    Ellipse semi-axes are tan(alpha/2), the paper's stated |s| bounds (14 is read that way).
    """
    s_x, s_y = image_point(p_c, w.sp_k_s, w.sp_k_g)
    e_fov = s_x**2 * (1.0 / half_tan_h**2) + s_y**2 * (1.0 / half_tan_v**2)  # (14)
    c_p1 = sigmoid(e_fov, 1.0, w.k_s1, w.k_g1)  # (15)
    # Target behind the camera: c_pz in [0, 1] blends (16) convexly; the behind-the-camera level is
    # k_g2 (the paper's c_pz = sigma(-z, 0, k_s2, k_g2) with k_g2 = 1 would make "behind" cheaper than
    # "in front but outside the FoV" and trap the target behind the image plane, see deviations).
    c_pz = sigmoid(-p_c[2], 0.0, w.k_s2, 1.0)
    c_p2 = w.k_g2 * c_pz + c_p1 * (1.0 - c_pz)  # (16)
    quad = p_c[0] ** 2 + p_c[1] ** 2 + (c_pz * p_c[2]) ** 2
    c_p = c_p2 * (1.0 + w.k_g_quad * quad + c_pz * pulse(p_c[0] ** 2, w.k_s3, w.k_g3))  # (17)
    return w.k_p * c_lock * c_p  # (18)


def speed_reference(n: int, horizon: int, v0: Expr, v_n: Expr) -> Expr:
    """(22a), (22c): v_ref = (1 - alpha) v0 + alpha v_N with alpha = n / N."""
    alpha = n / horizon
    return (1.0 - alpha) * v0 + alpha * v_n


def tracking_cost(
    p_w: Vector, yaw_rad: Expr, v_b: Vector, p_ref: Vector, yaw_ref_rad: Expr, v_ref: Expr, c_lock: Expr,
    w: TrackingWeights,
) -> Expr:
    """(19)-(23): J_T = k_T1 |p_err|^2 + k_T2 v_err^2 + k_T3 psi_dot^2 + (1 - c_lock) k_T4 |q_err|^2."""
    p_err = cs.vertcat(p_ref[0] - p_w[0], p_ref[1] - p_w[1], p_ref[2] - p_w[2])  # (21), xyz only
    speed = cs.sqrt(v_b[0] ** 2 + v_b[1] ** 2 + v_b[2] ** 2 + w.speed_eps)
    v_err = speed - v_ref  # (22b)
    # (19), (20): |q_err|^2 = |q(psi_ref) - q(psi)|^2 / 4 = (1 - cos(psi_ref - psi)) / 2
    q_err2 = 0.5 * (1.0 - cs.cos(yaw_ref_rad - yaw_rad))
    return (
        w.k_t1 * cs.sumsqr(p_err)
        + w.k_t2 * v_err**2
        + w.k_t3 * v_b[3] ** 2
        + (1.0 - c_lock) * w.k_t4 * q_err2
    )


def grasp_cost(p_w: Vector, v_b: Vector, p_vis_w: Vector, z_safe_m: Expr, w: GraspGains) -> Expr:
    """(24)-(27): stay above z_safe unless within the funnel around the target's xy; slow down in it."""
    c4 = 1.0 - sigmoid(p_w[2], z_safe_m, w.k_s4, w.k_g4)  # (24)
    d2 = (p_vis_w[0] - p_w[0]) ** 2 + (p_vis_w[1] - p_w[1]) ** 2
    c5 = 1.0 - pulse(d2, w.k_s5, w.k_g5)  # (25), k_s5 from (26)
    speed2 = v_b[0] ** 2 + v_b[1] ** 2 + v_b[2] ** 2
    return w.k_g1 * c4 * c5 * (1.0 + w.k_g2 * (z_safe_m - p_w[2]) ** 2) + w.k_g3 * (1.0 - c5) * speed2  # (27)


def ellipse_value(px: Expr, py: Expr, ox: Expr, oy: Expr, osx: Expr, osy: Expr) -> Expr:
    """Left side of (28): < 1 inside the axis-aligned ellipse with full axes (osx, osy)."""
    # Multiply by 4 / o_s^2 (parameter-only, shared across stages) instead of dividing per stage.
    return (px - ox) ** 2 * (4.0 / osx**2) + (py - oy) ** 2 * (4.0 / osy**2)


def margin_repulsion(px: Expr, py: Expr, ox: Expr, oy: Expr, osx: Expr, osy: Expr, margin_m: float,
                     k_margin: float) -> Expr:
    """Margin form of J_R,i (replaces (29)/(30)): k (h / h_b)^2 with h = max(0, 1 - e_m).

    e_m is (28) for the ellipse grown by margin_m on every side, so the cost and its gradient are
    exactly 0 beyond it and both are continuous there (h^2 has zero slope at h = 0). h_b is h on the
    inflated ellipse's minor-axis vertex: the cost there is k, and it rises quadratically inside.
    """
    e_m = ellipse_value(px, py, ox, oy, osx + 2.0 * margin_m, osy + 2.0 * margin_m)
    h = cs.fmax(0.0, 1.0 - e_m)
    r = 0.5 * cs.fmin(osx, osy)
    h_b = margin_m * (2.0 * r + margin_m) / (r + margin_m) ** 2  # 1 - (r / (r + m))^2
    return k_margin * (h / h_b) ** 2


def repulsion_cost(px: Expr, py: Expr, obstacles: Sequence[tuple[Expr, Expr, Expr, Expr]], w: RepulsionWeights) -> Expr:
    """(29)-(31): J_R = k_R sum_i c_R,i (1 + (1 - e_i)^2 gate(1 - e_i)), or the margin form.

    Paper form: c_R = k_g6 sigma(1 - e, 0, k_s6, 1) is (29) made non-negative; the garbled (30) is
    read as a quadratic term active only inside the ellipse (see docs/deviations.md). Its sigmoid
    reaches far outside the ellipse, so two obstacles close together form a wall; the margin form
    (``w.form == "margin"``, `margin_repulsion`) vanishes ``w.margin_m`` outside each ellipse.
    """
    total: Expr = 0.0
    if w.form == "margin":
        for ox, oy, osx, osy in obstacles:
            total = total + margin_repulsion(px, py, ox, oy, osx, osy, w.margin_m, w.k_margin)
        return w.k_r * total  # (31)
    for ox, oy, osx, osy in obstacles:
        e = ellipse_value(px, py, ox, oy, osx, osy)
        c_r = sigmoid(1.0 - e, 0.0, w.k_s6, w.k_g6)  # (29)
        total = total + c_r * (1.0 + (1.0 - e) ** 2 * sigmoid(1.0 - e, 0.0, w.k_s_inside, 1.0))  # (30)
    return w.k_r * total  # (31)


def effort_cost(u: Vector, q_u: tuple[float, float, float, float]) -> Expr:
    """(43): u^T Q_u u with diagonal Q_u."""
    return sum(q_u[i] * u[i] ** 2 for i in range(4))
