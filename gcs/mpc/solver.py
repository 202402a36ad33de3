"""Solver back-ends for the OCP: PANOC (alpaqa, compiled C), IPOPT (CasADi) as the reference, and the
classical multiple-shooting baselines (IPOPT and fatrop on ``ocp_ms``, optionally JIT-compiled).

Every back-end takes the start guess U0 and the packed parameter P and returns the raw outcome
(`RawSolve`); `make_backend` picks one by name (`BACKENDS`). Status is honest: ``converged`` (tolerance met), ``capped`` (iteration or time cap hit, or the line search
stopped making progress: the iterate is finite and usable but not certified), ``failed``
(non-finite iterate or a solver error: do not use it).
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import timedelta
from typing import Literal, Protocol, TypeAlias

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .build_cache import load_or_compile
from .config import SolverOptions
from .ocp import Ocp
from .ocp_ms import build_ms_ocp

__all__ = ["BACKENDS", "Backend", "IpoptBackend", "MsBackend", "PanocBackend", "RawSolve", "SolveStatus", "make_backend"]

SolveStatus = Literal["converged", "capped", "failed"]

# a CasADi option value (its own stub's _GenericType, minus Function)
_CasadiOption: TypeAlias = bool | int | float | str | Sequence["_CasadiOption"] | Mapping[str, "_CasadiOption"] | None

_IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_IPOPT_CAPPED = ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")


@dataclass(frozen=True, slots=True)
class RawSolve:
    """What a back-end returns: U (4N), status, solver detail text, iterations, solve time [s], J(U).

    ``cpu_time_s`` is the thread CPU time of the solve call: on a shared machine the wall-clock tail
    is mostly preemption, so benchmarks judge solver tails on it (wall time stays the real-time figure).
    """

    u: NDArray[np.float64]
    status: SolveStatus
    detail: str
    iterations: int
    solve_time_s: float
    cost: float = float("nan")
    cpu_time_s: float = float("nan")


class Backend(Protocol):
    """A solver for the built OCP: ``solve(U0, P)`` from a start guess for one parameter vector."""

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
        c0 = time.thread_time()
        try:
            u, stats = self._solver(self._problem, {"tolerance": self._tol}, u0.copy(), asynchronous=False)
            cpu = time.thread_time() - c0
        except Exception as exc:  # noqa: BLE001 (an alpaqa error must not escape the control tick)
            return RawSolve(u0.copy(), "failed", f"error: {exc}", 0, 0.0)
        status, detail = self._status_map.get(stats["status"], ("failed", str(stats["status"])))
        u = np.asarray(u, dtype=float)
        if not np.all(np.isfinite(u)):
            status, detail = "failed", "not_finite"
        cost = float(self._problem.eval_objective(u)) if status != "failed" else float("nan")
        return RawSolve(u, status, detail, int(stats["iterations"]), stats["elapsed_time"].total_seconds(), cost, cpu)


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
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            sol = self._solver(x0=u0, p=p, lbx=self._lbx, ubx=self._ubx)
            stats = self._solver.stats()
        except Exception as exc:  # noqa: BLE001 (CasADi raises RuntimeError and others on internal failures)
            return RawSolve(u0.copy(), "failed", f"error: {exc}", 0, time.perf_counter() - t0)
        elapsed, cpu = time.perf_counter() - t0, time.thread_time() - c0
        ret = str(stats.get("return_status", "unknown"))
        u = np.asarray(sol["x"].full(), dtype=float).ravel()
        if ret in _IPOPT_OK:
            status: SolveStatus = "converged"
        elif ret in _IPOPT_CAPPED:
            status = "capped"
        else:
            status = "failed"
        if not np.all(np.isfinite(u)):
            status = "failed"
        cost = float(sol["f"]) if status != "failed" else float("nan")
        return RawSolve(u, status, ret, int(stats.get("iter_count", 0)), elapsed, cost, cpu)


_JIT_OPTS: dict[str, _CasadiOption] = {"jit": True, "compiler": "shell", "jit_options": {"compiler": "gcc", "flags": ["-O3"]}}


class MsBackend:
    """IPOPT or fatrop on the multiple-shooting twin of the OCP (the strongest CasADi baselines).

    The states of the start guess are the rollout of the shifted inputs; no multiplier warm start.
    ``jit`` compiles the NLP's functions with gcc -O3 (about 30 s per build on this machine).
    """

    def __init__(self, ocp: Ocp, opts: SolverOptions, plugin: Literal["ipopt", "fatrop"], jit: bool) -> None:
        self.name = f"{plugin}_ms" + ("_jit" if jit else "")
        self._ms = build_ms_ocp(ocp)
        self._plugin = plugin
        o: dict[str, _CasadiOption] = {"print_time": False, "error_on_fail": False, "expand": True}
        if plugin == "ipopt":
            o["ipopt"] = {"tol": opts.ipopt_tol, "max_iter": opts.ipopt_max_iter,
                          "max_wall_time": opts.ipopt_max_time_s, "print_level": 0, "sb": "yes"}
        else:
            o.update(structure_detection="auto", equality=[True] * self._ms.n_g,
                     fatrop={"print_level": 0, "tol": opts.ipopt_tol, "max_iter": opts.ipopt_max_iter})
        workdir: contextlib.AbstractContextManager[object] = contextlib.nullcontext()
        if jit:  # CasADi writes its C and object files to the cwd and leaves some: build in a temp folder
            o.update(_JIT_OPTS, jit_name=self.name)
            workdir = contextlib.chdir(tempfile.mkdtemp(prefix="aerograsp_jit_"))
        with workdir:
            self._solver = cs.nlpsol(f"mpc_{self.name}", plugin, self._ms.nlp, o)
        self._zeros = np.zeros(self._ms.n_g)

    def solve(self, u0: NDArray[np.float64], p: NDArray[np.float64]) -> RawSolve:
        w0 = self._ms.guess(u0, p)
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            sol = self._solver(x0=w0, p=p, lbx=self._ms.lbw, ubx=self._ms.ubw, lbg=self._zeros, ubg=self._zeros)
            stats = self._solver.stats()
        except Exception as exc:  # noqa: BLE001 (CasADi raises RuntimeError and others on internal failures)
            return RawSolve(u0.copy(), "failed", f"error: {exc}", 0, time.perf_counter() - t0)
        elapsed, cpu = time.perf_counter() - t0, time.thread_time() - c0
        ret = str(stats.get("return_status", "unknown"))
        w = np.asarray(sol["x"].full(), dtype=float).ravel()
        u = w[self._ms.u_index]
        status: SolveStatus
        if bool(stats.get("success", False)) or ret in _IPOPT_OK:
            status = "converged"
        elif ret in _IPOPT_CAPPED or (self._plugin == "fatrop" and ret == "1"):  # fatrop: 1 = iteration cap
            status = "capped"
        else:
            status = "failed"
        if not np.all(np.isfinite(u)):
            status = "failed"
        cost = float(sol["f"]) if status != "failed" else float("nan")
        return RawSolve(u, status, ret, int(stats.get("iter_count", 0)), elapsed, cost, cpu)


BACKENDS = ("panoc", "ipopt", "ipopt_ms", "ipopt_ms_jit", "fatrop_ms", "fatrop_ms_jit")


def make_backend(name: str, ocp: Ocp, opts: SolverOptions) -> Backend:
    """Back-end by name: "panoc" (default, compiled), "ipopt" (reference) or a multiple-shooting baseline."""
    if name == "panoc":
        return PanocBackend(ocp, opts)
    if name == "ipopt":
        return IpoptBackend(ocp, opts)
    if name in ("ipopt_ms", "ipopt_ms_jit"):
        return MsBackend(ocp, opts, "ipopt", jit=name.endswith("_jit"))
    if name in ("fatrop_ms", "fatrop_ms_jit"):
        return MsBackend(ocp, opts, "fatrop", jit=name.endswith("_jit"))
    msg = f"MPC solver: must be one of {', '.join(BACKENDS)} (got {name!r})"
    raise ValueError(msg)
