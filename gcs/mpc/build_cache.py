"""Compile the OCP to C for alpaqa, once per formulation, in a user-settable cache directory.

Cache directory: env ``AEROGRASP_CACHE_DIR`` (default ``~/.cache/aerograsp``), sub-folder
``mpc/<problem name>``. The problem name carries N, N_o and the SHA-256 of the serialized CasADi
cost function, so any change to the formulation (weights, model, camera, code) lands in a new
folder and is rebuilt; an unchanged one loads its shared object in well under a second.
A file lock serialises concurrent builds of the same problem (tests, benchmark, CLI).
alpaqa drives CMake + Ninja (the PyPI ``cmake`` and ``ninja`` packages) and the system C compiler;
a failed build without one is `gcs.mpc.toolchain.CompilerMissingError`, naming what to install.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

import casadi as cs
import numpy as np
from numpy.typing import NDArray

from .ocp import Ocp
from .toolchain import MpcBuildError, find_c_compiler, require_c_compiler

__all__ = ["CompiledProblem", "MpcBuildError", "cache_dir", "load_or_compile"]


class VariableBounds(Protocol):
    """The box bounds (8d) on U of a compiled problem."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


class CompiledProblem(Protocol):
    """What the PANOC back-end uses of alpaqa's ``CasADiProblem`` (alpaqa ships .pyi files but no
    py.typed marker, so mypy would see it as untyped)."""

    param: NDArray[np.float64]  # P of (5), set before each solve

    @property
    def variable_bounds(self) -> VariableBounds: ...

    def eval_objective(self, x: NDArray[np.float64]) -> float: ...


def cache_dir() -> Path:
    """The aerograsp cache root: $AEROGRASP_CACHE_DIR or ~/.cache/aerograsp."""
    env = os.environ.get("AEROGRASP_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "aerograsp"


@contextlib.contextmanager
def _build_env(alpaqa_dir: Path) -> Iterator[None]:
    """Point alpaqa at our folder and put the pip-installed ninja first on PATH, then restore."""
    saved = {k: os.environ.get(k) for k in ("ALPAQA_CACHE_DIR", "PATH")}
    os.environ["ALPAQA_CACHE_DIR"] = str(alpaqa_dir)
    with contextlib.suppress(ImportError):
        import ninja

        os.environ["PATH"] = ninja.BIN_DIR + os.pathsep + os.environ.get("PATH", "")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def _quiet_fds(log_path: Path) -> Iterator[None]:
    """Send CMake/Ninja/loader chatter (written to fd 1 and 2) to a log file."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(log_path, "ab") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def load_or_compile(ocp: Ocp) -> CompiledProblem:
    """The compiled alpaqa problem for this OCP, built on first use."""
    import alpaqa
    from alpaqa import casadi_loader

    folder = cache_dir() / "mpc" / ocp.name
    folder.mkdir(parents=True, exist_ok=True)
    log_path = folder / "build.log"
    f = cs.Function("f", [ocp.u_sym, ocp.p_sym], [ocp.cost_expr])
    p0 = cs.DM.zeros(ocp.p_sym.shape[0]).full().ravel()
    try:
        with open(folder / ".lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            with _build_env(folder / "alpaqa"), _quiet_fds(log_path):
                so = casadi_loader.generate_and_compile_casadi_problem_no_load(
                    f, None, C=(ocp.lower, ocp.upper), param=p0, name=ocp.name
                )
                problem: CompiledProblem = alpaqa.load_casadi_problem(str(so))
    except Exception as exc:  # foreign errors (CMake, compiler, loader) become ours, once
        if find_c_compiler() is None:  # the usual cause on a fresh machine: say what to install
            require_c_compiler()
        msg = f"MPC build: compiling {ocp.name} failed ({exc}); see {log_path}"
        raise MpcBuildError(msg) from exc
    problem.variable_bounds.lower = ocp.lower
    problem.variable_bounds.upper = ocp.upper
    return problem
