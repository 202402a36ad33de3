"""The OCP (8) in single-shooting form, built once per configuration with CasADi SX.

Decision variables: U = (u_0, ..., u_{N-1}) stacked, 4N values, box-bounded (8d).
Parameter: P = (x_init (8), z (11 + 4 N_o)) with z as in (5) (see params.py).
Cost: sum_{n=0}^{N-1} [ J_U(u_n) + J_x(x_{n+1}, n+1) ], J_x = J_P + J_T + J_G + J_R (42); the
terminal cost E of (8a) is the stage state cost at x_N, i.e. the last summand (the paper gives no E).
Dynamics: (6) with forward Euler at T_s (8c); u and v are in the yaw-rotated body frame.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .config import MpcConfig
from .costs import (
    Expr,
    Vector,
    camera_point,
    effort_cost,
    grasp_cost,
    perception_cost,
    repulsion_cost,
    speed_reference,
    tracking_cost,
)

__all__ = ["Ocp", "build_ocp", "euler_step", "rollout", "stage_state_cost"]


def euler_step(x: Vector | NDArray[np.float64], u: Vector | NDArray[np.float64], cfg: MpcConfig) -> Vector:
    """(6) integrated with forward Euler over T_s: x = (p_xyz, yaw, v_xyz, v_yaw), u in body frame."""
    ts = cfg.ts_s
    k, tau = cfg.model.k, cfg.model.tau_s
    c, s = cs.cos(x[3]), cs.sin(x[3])
    p_next = cs.vertcat(
        x[0] + ts * (c * x[4] - s * x[5]),  # R_z(psi) v_xyz
        x[1] + ts * (s * x[4] + c * x[5]),
        x[2] + ts * x[6],
        x[3] + ts * x[7],
    )
    v_next = cs.vertcat(*[x[4 + i] + ts * (k[i] * u[i] - x[4 + i]) / tau[i] for i in range(4)])
    return cs.vertcat(p_next, v_next)


def rollout(x0: NDArray[np.float64], u: NDArray[np.float64], cfg: MpcConfig) -> NDArray[np.float64]:
    """States x_0..x_N (N + 1, 8) of (6) with forward Euler for inputs u (N, 4), on plain floats.

    The same arithmetic as ``euler_step``; a float loop is ~3x cheaper per tick than calling the
    CasADi function through its virtual machine.
    """
    ts = cfg.ts_s
    x, y, z, psi, vx, vy, vz, vp = (float(v) for v in x0)
    a0, a1, a2, a3 = (ts / t for t in cfg.model.tau_s)
    b0, b1, b2, b3 = (ts * k / t for k, t in zip(cfg.model.k, cfg.model.tau_s, strict=True))
    out = [(x, y, z, psi, vx, vy, vz, vp)]
    for u0, u1, u2, u3 in np.asarray(u, dtype=float).reshape(-1, 4).tolist():
        c, s = math.cos(psi), math.sin(psi)
        x, y, z, psi = x + ts * (c * vx - s * vy), y + ts * (s * vx + c * vy), z + ts * vz, psi + ts * vp
        vx, vy, vz, vp = vx + b0 * u0 - a0 * vx, vy + b1 * u1 - a1 * vy, vz + b2 * u2 - a2 * vz, vp + b3 * u3 - a3 * vp
        out.append((x, y, z, psi, vx, vy, vz, vp))
    return np.array(out)


def stage_state_cost(x: Vector, n: int, z: cs.SX, cfg: MpcConfig, n_o: int) -> Expr:
    """J_P + J_T + J_G + J_R of (42) at state x of stage n, parameters z of (5)."""
    p_w, yaw, v_b = x[0:3], x[3], x[4:8]
    p_ref, yaw_ref, v0, v_n = z[0:3], z[3], z[4], z[5]
    p_vis, c_lock, z_safe = z[6:9], z[9], z[10]
    cam = cfg.camera
    p_c = camera_point(p_w, yaw, p_vis, cam.rotation_body_cam(), np.asarray(cam.offset_body_m))
    j_p = perception_cost(p_c, c_lock, cfg.perception, cam.half_tan_h, cam.half_tan_v)
    v_ref = speed_reference(n, cfg.horizon, v0, v_n)
    j_t = tracking_cost(p_w, yaw, v_b, p_ref, yaw_ref, v_ref, c_lock, cfg.tracking)
    j_g = grasp_cost(p_w, v_b, p_vis, z_safe, _GraspView(cfg))
    obs = [(z[11 + 4 * i], z[12 + 4 * i], z[13 + 4 * i], z[14 + 4 * i]) for i in range(n_o)]
    j_r = repulsion_cost(p_w[0], p_w[1], obs, cfg.repulsion)
    return j_p + j_t + j_g + j_r


class _GraspView:
    """GraspWeights with k_s5 resolved, in the attribute shape grasp_cost reads."""

    def __init__(self, cfg: MpcConfig) -> None:
        g = cfg.grasp
        self.k_g1, self.k_g2, self.k_g3 = g.k_g1, g.k_g2, g.k_g3
        self.k_s4, self.k_g4, self.k_s5, self.k_g5 = g.k_s4, g.k_g4, g.k_s5, g.k_g5


@dataclass(frozen=True)
class Ocp:
    """The built problem: symbols, expressions, CasADi functions, bounds and a formulation hash.

    ``config`` is the formulation-only view (solver options, carrot speed and body radius at their
    defaults): read those from the caller's own MpcConfig.
    """

    config: MpcConfig
    u_sym: cs.SX
    p_sym: cs.SX
    cost_expr: cs.SX
    cost_fn: cs.Function  # J(U, P) -> scalar
    grad_fn: cs.Function  # dJ/dU(U, P) -> 4N
    rollout_fn: cs.Function  # X(U, P) -> 8 x (N + 1)
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    formulation_hash: str

    @property
    def n_u(self) -> int:
        return 4 * self.config.horizon

    @property
    def name(self) -> str:
        c = self.config
        return f"aerograsp_mpc_N{c.horizon}_No{c.n_obstacles}_{self.formulation_hash[:16]}"


def _formulation_only(cfg: MpcConfig) -> MpcConfig:
    """Drop the fields that do not change the compiled problem, so the build cache is shared."""
    return cfg.model_copy(update={"solver": type(cfg.solver)(), "solver_name": "panoc", "v_max_m_s": 0.5,
                                  "body_radius_m": 0.0, "hull_radius_m": None})


def build_ocp(cfg: MpcConfig) -> Ocp:
    """Build (or reuse) the OCP for this configuration; the same formulation gives the same object."""
    return _build_cached(_formulation_only(cfg))


@functools.lru_cache(maxsize=16)
def _build_cached(cfg: MpcConfig) -> Ocp:
    n_h, n_o = cfg.horizon, cfg.n_obstacles
    u = cs.SX.sym("U", 4 * n_h)
    p = cs.SX.sym("P", cfg.n_params)
    x: Vector = p[0:8]
    z = p[8:]
    total = cs.SX(0)
    xs = [x]
    for n in range(n_h):
        u_n = u[4 * n : 4 * n + 4]
        x = euler_step(x, u_n, cfg)
        xs.append(x)
        total = total + effort_cost(u_n, cfg.q_u) + stage_state_cost(x, n + 1, z, cfg, n_o)
    total = cs.cse(total)  # share repeated subexpressions (cos/sin of yaw, ...): ~10 % fewer operations
    cost_fn = cs.Function("J", [u, p], [total])
    grad_fn = cs.Function("dJ", [u, p], [cs.gradient(total, u)])
    rollout_fn = cs.Function("X", [u, p], [cs.horzcat(*xs)])
    bound = np.tile([cfg.u_max_m_s] * 3 + [cfg.u_max_yaw_rad_s], n_h)
    digest = hashlib.sha256(cost_fn.serialize().encode()).hexdigest()
    return Ocp(cfg, u, p, total, cost_fn, grad_fn, rollout_fn, -bound, bound, digest)
