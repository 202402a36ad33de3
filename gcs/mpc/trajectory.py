"""TrajectoryMpc: the sans-IO trajectory generator the mission calls every control tick.

Theory of operation: the OCP for (N, N_o) is built once (ocp.py) and, for PANOC, compiled once
(build_cache.py). Each ``solve(x0, params, t_s)`` packs P = (x0, z), starts the solver from the
previous solution shifted by the elapsed vehicle time (a cold start, `straight_guess`, on the first
call, after a failure, on a time jump backwards or beyond the horizon), and returns an ``MpcResult`` that is never
None: on ``failed`` the command is zero velocity (hover) and the previous plan is dropped.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .carrot import carrot
from .config import MpcConfig
from .costs import speed_reference
from .obstacles import Ellipse, select_obstacles
from .ocp import Ocp, build_ocp, rollout
from .params import MpcParams, pack_params
from .solver import Backend, SolveStatus, make_backend

__all__ = ["MpcResult", "TrajectoryMpc"]


@dataclass(frozen=True, slots=True)
class MpcResult:
    """One solve.

    Attributes:
        u: first input (vx, vy, vz [m/s], yaw rate [rad/s]). vx, vy, vz are in the yaw-rotated body
            frame (FLU heading frame: x forward, y left, z up, roll and pitch ignored); yaw rate is
            counter-clockwise positive. Send as a body-frame velocity setpoint (FRD: negate y, z and
            the yaw rate). Zero when status is "failed".
        U: all inputs, shape (N, 4), same frame.
        X: predicted states x_0..x_N, shape (N + 1, 8): (x, y, z [m] ENU, yaw [rad], body velocities).
        status: "converged", "capped" (iteration/time cap or no progress; usable) or "failed".
        cost: J of (8a) at U [-] (nan when failed).
        iterations: solver iterations.
        solve_time_s: solver time [s] as measured by the solver (wall clock, diagnostics only).
        t_s: the vehicle time of this solve [s].
        warm_started: whether the start guess came from the previous solution.
        detail: the solver's own status text.
        solve_cpu_s: thread CPU time of the solve [s] (diagnostics: the tail without preemption).
    """

    u: NDArray[np.float64]
    U: NDArray[np.float64]
    X: NDArray[np.float64]
    status: SolveStatus
    cost: float
    iterations: int
    solve_time_s: float
    t_s: float
    warm_started: bool
    detail: str
    solve_cpu_s: float = float("nan")

    @property
    def ok(self) -> bool:
        """True unless the solve failed."""
        return self.status != "failed"


class TrajectoryMpc:
    """The perception-, grasp- and obstacle-aware NMPC of the paper (8), (42).

    Args:
        config: the MPC configuration (defaults: the paper's N = 26, Ts = 0.1 s, N_o = 2).
        solver: "panoc" (compiled alpaqa, the paper's), "ipopt" (CasADi reference) or one of the
            multiple-shooting baselines of ``solver.BACKENDS``; default ``config.solver_name``. The
            first PANOC instance of a formulation compiles it (10-60 s) unless the cache holds it.
    """

    def __init__(self, config: MpcConfig | None = None, solver: str | None = None) -> None:
        self.config = config or MpcConfig()
        self.ocp: Ocp = build_ocp(self.config)
        self.solver_name = solver or self.config.solver_name
        self._backend: Backend = make_backend(self.solver_name, self.ocp, self.config.solver)
        self._prev_u: NDArray[np.float64] | None = None
        self._prev_t_s: float | None = None

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._prev_u = None
        self._prev_t_s = None

    def initial_guess(self, t_s: float, x0: ArrayLike | None = None,
                      params: MpcParams | None = None) -> tuple[NDArray[np.float64], bool]:
        """The start guess U0 (4N) for a solve at t_s and whether it is a warm start.

        Warm: the previous U shifted by the elapsed time (linear interpolation between stages,
        the last input repeated), i.e. exactly "drop u_0, repeat u_{N-1}" when called every T_s.
        Cold (first solve, after a gap longer than the horizon or a failure): `straight_guess` when
        the state and parameters are given, else zeros.
        """
        n_h, ts = self.config.horizon, self.config.ts_s
        if not self.config.solver.warm_start or self._prev_u is None or self._prev_t_s is None:
            return self._cold_guess(x0, params), False
        shift = (t_s - self._prev_t_s) / ts
        if not 0.0 <= shift <= n_h:
            return self._cold_guess(x0, params), False
        prev = self._prev_u.reshape(n_h, 4)
        q = np.minimum(np.arange(n_h) + shift, n_h - 1)
        i0 = np.floor(q).astype(int)
        i1 = np.minimum(i0 + 1, n_h - 1)
        frac = (q - i0)[:, None]
        guess = prev[i0] * (1.0 - frac) + prev[i1] * frac
        return guess.ravel(), True

    def _cold_guess(self, x0: ArrayLike | None, params: MpcParams | None) -> NDArray[np.float64]:
        if x0 is None or params is None:
            return np.zeros(4 * self.config.horizon)
        return self.straight_guess(x0, params)

    def straight_guess(self, x0: ArrayLike, params: MpcParams) -> NDArray[np.float64]:
        """A cold start: straight at the carrot p_ref at each stage's speed reference (22a), held
        through the model's steady state v = k u of (6), in body axes; no yaw rate.

        From zeros (hover), PANOC needed 110-140 iterations (1.4-1.9 ms) for the first plan of each
        garage leg; from this guess 30-75. The converged plan is the same to the solver's tolerance.
        """
        n_h = self.config.horizon
        x = np.asarray(x0, dtype=float)
        dx, dy, dz = (params.p_ref_m[i] - float(x[i]) for i in range(3))
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        guess = np.zeros((n_h, 4))
        if dist < 1e-6:
            return guess.ravel()
        c, s = math.cos(float(x[3])), math.sin(float(x[3]))
        bx, by, bz = (c * dx + s * dy) / dist, (-s * dx + c * dy) / dist, dz / dist  # unit direction, body axes
        inv_k = [1.0 / k if abs(k) > 1e-9 else 0.0 for k in self.config.model.k[:3]]  # a zero gain: no push
        for n in range(n_h):
            v = float(speed_reference(n, n_h, params.v0_m_s, params.v_n_m_s))
            guess[n, :3] = (bx * v * inv_k[0], by * v * inv_k[1], bz * v * inv_k[2])
        return guess.ravel()

    def solve(self, x0: ArrayLike, params: MpcParams, t_s: float) -> MpcResult:
        """Solve the OCP from state x0 (8: x, y, z, yaw ENU; vx, vy, vz, vyaw body) at vehicle time t_s.

        Raises:
            ValueError: x0 or params malformed (wrong sizes, non-finite, c_lock outside [0, 1]).
        """
        n_h, n_o = self.config.horizon, self.config.n_obstacles
        p = pack_params(np.asarray(x0, dtype=float), params, n_o)
        u0, warm = self.initial_guess(t_s, x0, params)
        raw = self._backend.solve(u0, p)
        if raw.status == "failed":
            self.reset()
            u_all = np.zeros((n_h, 4))
        else:
            self._prev_u, self._prev_t_s = raw.u.copy(), t_s
            u_all = raw.u.reshape(n_h, 4)
        x_pred = rollout(p[:8], u_all, self.config)
        return MpcResult(
            u=u_all[0].copy(),
            U=u_all,
            X=x_pred,
            status=raw.status,
            cost=raw.cost,
            iterations=raw.iterations,
            solve_time_s=raw.solve_time_s,
            t_s=t_s,
            warm_started=warm,
            detail=raw.detail,
            solve_cpu_s=raw.cpu_time_s,
        )

    def params_for_goal(
        self,
        x0: ArrayLike,
        goal_m: Sequence[float],
        yaw_ref_rad: float,
        p_vis_m: Sequence[float],
        c_lock: float,
        z_safe_m: float,
        obstacles: Iterable[Ellipse] = (),
    ) -> MpcParams:
        """z of (5) for chasing goal_m: carrot (44)-(47) plus the N_o nearest inflated obstacles.

        To turn the grasp funnel off (transit, drop-off), pass ``z_safe_m=FUNNEL_OFF_Z_SAFE_M``.
        """
        x = np.asarray(x0, dtype=float)
        cfg = self.config
        c = carrot(x[:3], goal_m, cfg.w_max_m, cfg.v_max_m_s)
        slots = select_obstacles(obstacles, float(x[0]), float(x[1]), cfg.n_obstacles, cfg.body_radius_m)
        return MpcParams(
            p_ref_m=c.p_ref_m,
            yaw_ref_rad=yaw_ref_rad,
            v0_m_s=c.v0_m_s,
            v_n_m_s=c.v_n_m_s,
            p_vis_m=(float(p_vis_m[0]), float(p_vis_m[1]), float(p_vis_m[2])),
            c_lock=c_lock,
            z_safe_m=z_safe_m,
            obstacles=tuple(slots),
        )

    def step_model(self, x: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """The prediction model (6) with forward Euler over T_s: the plant of the numerical scenarios."""
        x_next: NDArray[np.float64] = rollout(np.asarray(x, dtype=float), np.asarray(u, dtype=float).reshape(1, 4),
                                              self.config)[1]
        return x_next
