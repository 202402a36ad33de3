"""Solver back-ends for the OCP: PANOC (alpaqa, compiled C) and IPOPT (CasADi) as the reference.

Both take the start guess U0 and the packed parameter P and return the raw outcome. Status is
honest: ``converged`` (tolerance met), ``capped`` (iteration or time cap hit, or the line search
stopped making progress: the iterate is finite and usable but not certified), ``failed``
(non-finite iterate or a solver error: do not use it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import timedelta
from typing import Literal, Protocol

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .build_cache import load_or_compile
from .config import SolverOptions
from .ocp import Ocp

__all__ = ["Backend", "IpoptBackend", "PanocBackend", "RawSolve", "SolveStatus", "make_backend"]

SolveStatus = Literal["converged", "capped", "failed"]


@dataclass(frozen=True, slots=True)
class RawSolve:
    """What a back-end returns: U (4N), status, solver detail text, iterations, solve time [s], J(U)."""

    u: NDArray[np.float64]
    status: SolveStatus
    detail: str
    iterations: int
    solve_time_s: float
    cost: float = float("nan")


class Backend(Protocol):
    name: str

    def solve(self, u0: NDArray[np.float64], p: NDArray[np.float64]) -> RawSolve: ...


class PanocBackend:
    """alpaqa PANOC with L-BFGS directions on the compiled single-shooting problem (the paper's)."""

    name = "panoc"

    def __init__(self, ocp: Ocp, opts: SolverOptions) -> None:
        import alpaqa as pa

        self._pa = pa
        self._problem = load_or_compile(ocp)
        params: dict[str, object] = {
            "max_iter": opts.panoc_max_iter,
            "max_time": timedelta(seconds=opts.max_time_s),
            "stop_crit": pa.PANOCStopCrit.ApproxKKT,
        }
        # Eager: f and grad f in one compiled pass at each new iterate. The lazy default evaluates
        # f, then grad f separately (which recomputes f): measured 2x slower here, same iterates.
        params["eager_gradient_eval"] = True
        self._solver = pa.PANOCSolver(params, pa.LBFGSDirection({"memory": opts.panoc_lbfgs_memory}))
        self._tol = opts.panoc_tolerance
        self._status_map: dict[object, tuple[SolveStatus, str]] = {
            pa.SolverStatus.Converged: ("converged", "converged"),
            pa.SolverStatus.MaxIter: ("capped", "max_iter"),
            pa.SolverStatus.MaxTime: ("capped", "max_time"),
            pa.SolverStatus.NoProgress: ("capped", "no_progress"),
            pa.SolverStatus.NotFinite: ("failed", "not_finite"),
        }

    def solve(self, u0: NDArray[np.float64], p: NDArray[np.float64]) -> RawSolve:
        self._problem.param = p
        try:
            u, stats = self._solver(self._problem, {"tolerance": self._tol}, u0.copy(), asynchronous=False)
        except Exception as exc:  # noqa: BLE001 (an alpaqa error must not escape the control tick)
            return RawSolve(u0.copy(), "failed", f"error: {exc}", 0, 0.0)
        status, detail = self._status_map.get(stats["status"], ("failed", str(stats["status"])))
        u = np.asarray(u, dtype=float)
        if not np.all(np.isfinite(u)):
            status, detail = "failed", "not_finite"
        cost = float(self._problem.eval_objective(u)) if status != "failed" else float("nan")
        return RawSolve(u, status, detail, int(stats["iterations"]), stats["elapsed_time"].total_seconds(), cost)


class IpoptBackend:
    """IPOPT (exact Hessian, MUMPS) on the same single-shooting problem; the correctness oracle."""

    name = "ipopt"

    def __init__(self, ocp: Ocp, opts: SolverOptions) -> None:
        nlp = {"x": ocp.u_sym, "p": ocp.p_sym, "f": ocp.cost_expr}
        ipopt: dict[str, str | int | float] = {
            "tol": opts.ipopt_tol,
            "max_iter": opts.ipopt_max_iter,
            "max_wall_time": opts.ipopt_max_time_s,
            "print_level": 0,
            "sb": "yes",
        }
        self._solver = cs.nlpsol("mpc_ipopt", "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "error_on_fail": False})
        self._lbx, self._ubx = ocp.lower, ocp.upper

    def solve(self, u0: NDArray[np.float64], p: NDArray[np.float64]) -> RawSolve:
        t0 = time.perf_counter()
        try:
            sol = self._solver(x0=u0, p=p, lbx=self._lbx, ubx=self._ubx)
            stats = self._solver.stats()
        except Exception as exc:  # noqa: BLE001 (CasADi raises RuntimeError and others on internal failures)
            return RawSolve(u0.copy(), "failed", f"error: {exc}", 0, time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        ret = str(stats.get("return_status", "unknown"))
        u = np.asarray(sol["x"].full(), dtype=float).ravel()
        if ret in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            status: SolveStatus = "converged"
        elif ret in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"):
            status = "capped"
        else:
            status = "failed"
        if not np.all(np.isfinite(u)):
            status = "failed"
        cost = float(sol["f"]) if status != "failed" else float("nan")
        return RawSolve(u, status, ret, int(stats.get("iter_count", 0)), elapsed, cost)


def make_backend(name: str, ocp: Ocp, opts: SolverOptions) -> Backend:
    """Back-end by name: "panoc" (default, compiled) or "ipopt" (reference), with its caps."""
    if name == "panoc":
        return PanocBackend(ocp, opts)
    if name == "ipopt":
        return IpoptBackend(ocp, opts)
    msg = f"MPC solver: must be 'panoc' or 'ipopt' (got {name!r})"
    raise ValueError(msg)
