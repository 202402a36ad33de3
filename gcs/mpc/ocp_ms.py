"""The OCP (8) in multiple-shooting form, for the classical baselines (IPOPT, fatrop).

Same cost, model and input bounds as the single-shooting ``ocp.py`` (its ``euler_step`` and
``stage_state_cost``), but the states are decision variables too, ordered stage by stage as fatrop's
structure detection needs: w = (x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N), with the equality
constraints g = (x_0 - x_init; x_{k+1} - F(x_k, u_k)) = 0 in the same order. Its optimum is the
single-shooting one, so the closed loop agrees with PANOC's to the solvers' tolerances.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .config import MpcConfig
from .costs import effort_cost
from .ocp import Ocp, euler_step, rollout, stage_state_cost

__all__ = ["MsOcp", "build_ms_ocp"]

_NX, _NU = 8, 4


@dataclass(frozen=True)
class MsOcp:
    """The multiple-shooting NLP: CasADi dict (x, p, f, g), bounds on w and g, and the index of u."""

    nlp: dict[str, cs.SX]
    lbw: NDArray[np.float64]
    ubw: NDArray[np.float64]
    n_g: int
    u_index: NDArray[np.int64]  # positions of u_0..u_{N-1} (stacked, 4N) inside w
    config: MpcConfig

    def guess(self, u0: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
        """w from the input guess: the states are the rollout of u0 from x_init (a feasible start)."""
        n_h = self.config.horizon
        xs = rollout(p[:_NX], u0.reshape(n_h, _NU), self.config)
        w = np.empty(self.lbw.size)
        for k in range(n_h):
            w[k * (_NX + _NU): k * (_NX + _NU) + _NX] = xs[k]
            w[k * (_NX + _NU) + _NX: (k + 1) * (_NX + _NU)] = u0[_NU * k: _NU * (k + 1)]
        w[n_h * (_NX + _NU):] = xs[n_h]
        return w


def build_ms_ocp(ocp: Ocp) -> MsOcp:
    """The multiple-shooting twin of a built single-shooting OCP (same formulation, same P)."""
    return _build_cached(ocp.config)


@functools.lru_cache(maxsize=8)
def _build_cached(cfg: MpcConfig) -> MsOcp:
    n_h, n_o = cfg.horizon, cfg.n_obstacles
    p = cs.SX.sym("P", cfg.n_params)
    x_init, z = p[0:_NX], p[_NX:]
    xs = [cs.SX.sym(f"x{k}", _NX) for k in range(n_h + 1)]
    us = [cs.SX.sym(f"u{k}", _NU) for k in range(n_h)]
    w: list[cs.SX] = []
    g: list[cs.SX] = [xs[0] - x_init]
    total = cs.SX(0)
    for k in range(n_h):
        w += [xs[k], us[k]]
        g.append(xs[k + 1] - euler_step(xs[k], us[k], cfg))  # (8c)
        total = total + effort_cost(us[k], cfg.q_u) + stage_state_cost(xs[k + 1], k + 1, z, cfg, n_o)
    w.append(xs[n_h])
    ub_u = np.array([cfg.u_max_m_s] * 3 + [cfg.u_max_yaw_rad_s])
    ubw = np.concatenate([np.r_[np.full(_NX, np.inf), ub_u]] * n_h + [np.full(_NX, np.inf)])
    stride = _NX + _NU
    u_index = np.concatenate([np.arange(k * stride + _NX, (k + 1) * stride) for k in range(n_h)])
    nlp = {"x": cs.vertcat(*w), "p": p, "f": total, "g": cs.vertcat(*g)}
    return MsOcp(nlp, -ubw, ubw, _NX * (n_h + 1), u_index, cfg)
