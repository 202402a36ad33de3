"""The paper's numerical validation (scenarios 1-3, Figs. 7-9): the MPC in closed loop with its model.

The plant is the prediction model (6) itself with forward Euler at T_s (as the paper's MATLAB
simulation); the first input of each solve is applied for one T_s. Starts, references, visual targets,
obstacle and safety altitude are the paper's; the circle speed, carrot and c_lock fade are the
readings recorded in docs/deviations.md.

  S1: start (2, -2, 1) m, yaw 225 deg; target (0, 0, 0); circle r = 2 m CCW at 0.2 rad/s, z = 1 m;
      obstacle o1 = (0, 2, 2, 1) m. Keeps the target in view, leaves the circle around o1.
  S2: as S1 but yaw 45 deg (camera pointing away): turns almost 180 deg to regain the target.
  S3: start (2, 0, 2) m, yaw -90 deg; goal and target (-1.5, 0, 0) m, yaw 45 deg; z_safe 0.5 m;
      c_lock fades out between 1.0 m and 0.3 m xy distance. Stays high, then descends onto the target.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aerocommon.constants import ExitCode
from gcs.mpc.config import MpcConfig, RepulsionWeights, SolverOptions
from gcs.mpc.obstacles import Ellipse, distance_to_ellipse
from gcs.mpc.trajectory import MpcResult, TrajectoryMpc
from scenarios.mpc_plot import plot_run
from scenarios.options import ScenarioOptions

__all__ = ["SCENARIOS", "ScenarioRun", "ScenarioSpec", "main", "run_scenario", "scenario_config", "target_in_fov"]

FUNNEL_RADIUS_M = 0.3  # "close in xy" for the altitude check of S3


@dataclass(frozen=True)
class ScenarioSpec:
    """One numerical scenario: start state, references as functions of time, target, obstacles."""

    name: str
    x0: tuple[float, ...]
    p_vis_m: tuple[float, float, float]
    goal: Callable[[float], tuple[float, float, float]]
    yaw_ref: Callable[[NDArray[np.float64]], float]
    c_lock: Callable[[NDArray[np.float64]], float]
    z_safe_m: float
    obstacles: tuple[Ellipse, ...]
    duration_s: float = 20.0


def _circle(t_s: float) -> tuple[float, float, float]:
    ang = -math.pi / 4.0 + 0.2 * t_s  # starts at the UAV's bearing, 0.4 m/s counter-clockwise
    return (2.0 * math.cos(ang), 2.0 * math.sin(ang), 1.0)


def _look_at_target(x: NDArray[np.float64]) -> float:
    """Body yaw that points the default camera (body -y) at the origin horizontally."""
    return math.atan2(-x[1], -x[0]) + math.pi / 2.0


def _s3_fade(x: NDArray[np.float64]) -> float:
    d_xy = math.hypot(x[0] + 1.5, x[1])
    return min(1.0, max(0.0, (d_xy - 0.3) / 0.7))


_O1 = Ellipse(0.0, 2.0, 2.0, 1.0)
SCENARIOS: dict[str, ScenarioSpec] = {
    "1": ScenarioSpec("1", (2.0, -2.0, 1.0, math.radians(225.0), 0, 0, 0, 0), (0.0, 0.0, 0.0), _circle,
                      _look_at_target, lambda x: 1.0, 0.5, (_O1,)),
    "2": ScenarioSpec("2", (2.0, -2.0, 1.0, math.radians(45.0), 0, 0, 0, 0), (0.0, 0.0, 0.0), _circle,
                      _look_at_target, lambda x: 1.0, 0.5, (_O1,)),
    "3": ScenarioSpec("3", (2.0, 0.0, 2.0, math.radians(-90.0), 0, 0, 0, 0), (-1.5, 0.0, 0.0),
                      lambda t: (-1.5, 0.0, 0.0), lambda x: math.radians(45.0), _s3_fade, 0.5, ()),
}


def target_in_fov(x: NDArray[np.float64], p_vis_m: tuple[float, float, float], cfg: MpcConfig) -> bool:
    """The real (rectangular) FoV test: target in front and |s_x|, |s_y| within tan(alpha / 2)."""
    c, s = math.cos(x[3]), math.sin(x[3])
    d = np.asarray(p_vis_m) - x[:3]
    d_b = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]) - np.asarray(cfg.camera.offset_body_m)
    p_c = cfg.camera.rotation_body_cam().T @ d_b
    if p_c[2] <= 0.0:
        return False
    return abs(p_c[0] / p_c[2]) < cfg.camera.half_tan_h and abs(p_c[1] / p_c[2]) < cfg.camera.half_tan_v


@dataclass
class ScenarioRun:
    """The closed-loop record: t (K), states (K + 1, 8), inputs (K, 4), per-solve results."""

    spec: ScenarioSpec
    config: MpcConfig
    solver: str
    t_s: NDArray[np.float64]
    states: NDArray[np.float64]
    inputs: NDArray[np.float64]
    in_fov: NDArray[np.bool_]
    results: list[MpcResult] = field(default_factory=list)
    wall_time_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        """The scenario summary of DESIGN.md, plus acceptance checks and solver statistics."""
        spec, xs = self.spec, self.states
        goal = np.asarray(spec.goal(self.t_s[-1] + self.config.ts_s))
        final_err = float(np.linalg.norm(xs[-1, :3] - goal))
        yaw_err = float(abs(math.remainder(spec.yaw_ref(xs[-1]) - xs[-1, 3], 2 * math.pi)))
        clear = [min(distance_to_ellipse(o, x[0], x[1]) for o in spec.obstacles) for x in xs] if spec.obstacles else []
        d_xy = np.hypot(xs[:, 0] - spec.p_vis_m[0], xs[:, 1] - spec.p_vis_m[1])
        outside = xs[d_xy > FUNNEL_RADIUS_M, 2]
        ms = np.array([r.solve_time_s * 1e3 for r in self.results])
        its = np.array([r.iterations for r in self.results])
        statuses = {s: sum(r.status == s for r in self.results) for s in ("converged", "capped", "failed")}
        half = len(self.in_fov) // 2
        out: dict[str, Any] = {
            "scenario": spec.name,
            "final_position_error_m": final_err,
            "final_yaw_error_rad": yaw_err,
            "target_in_fov_fraction": float(np.mean(self.in_fov)),
            "min_obstacle_clearance_m": float(min(clear)) if clear else None,
            "min_altitude_outside_funnel_m": float(outside.min()) if outside.size else None,
            "mpc_solve_ms": {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)),
                             "max": float(ms.max())},
            "solver": self.solver,
            "iterations": {"p50": float(np.median(its)), "max": int(its.max())},
            "solve_status": statuses,
            "duration_s": spec.duration_s,
            "wall_time_s": self.wall_time_s,
            "target_in_fov_at_start": bool(self.in_fov[0]),
            "target_in_fov_fraction_second_half": float(np.mean(self.in_fov[half:])),
        }
        out["checks"] = _checks(out)
        out["accepted"] = all(out["checks"].values())
        return out


def _checks(s: dict[str, Any]) -> dict[str, bool]:
    """The issue's acceptance criteria for each scenario."""
    if s["scenario"] == "3":
        return {"final_error_below_5cm": s["final_position_error_m"] < 0.05,
                "altitude_at_least_0.45m_outside_funnel": (s["min_altitude_outside_funnel_m"] or 0.0) >= 0.45}
    checks = {"never_inside_obstacle": (s["min_obstacle_clearance_m"] or 0.0) > 0.0}
    if s["scenario"] == "1":
        checks["target_in_fov_at_least_90pct"] = s["target_in_fov_fraction"] >= 0.9
    else:
        checks["starts_out_of_view"] = not s["target_in_fov_at_start"]
        checks["regains_target"] = s["target_in_fov_fraction_second_half"] >= 0.9
    return checks


def scenario_config() -> MpcConfig:
    """The paper's validation configuration: defaults, point-mass vehicle (no body-radius inflation).

    The solver time cap is raised to 1 s so the closed loop (and every pass/fail) does not depend
    on how busy the machine is; the iteration cap still applies.
    """
    # The paper's soft repulsion (29)/(30), as validated there; missions default to the margin form.
    return MpcConfig(body_radius_m=0.0, repulsion=RepulsionWeights(form="paper"), solver=SolverOptions(max_time_s=1.0))


def run_scenario(which: str, solver: str = "panoc", config: MpcConfig | None = None,
                 mpc: TrajectoryMpc | None = None) -> ScenarioRun:
    """Run scenario "1", "2" or "3" in closed loop and return the record.

    Args:
        which: scenario id.
        solver: "panoc" or "ipopt" (ignored when mpc is given).
        config: MPC configuration (default ``scenario_config()``).
        mpc: an existing TrajectoryMpc to reuse (its previous solution is reset first).
    """
    if which not in SCENARIOS:
        msg = f"scenario: must be one of {sorted(SCENARIOS)} (got {which!r})"
        raise ValueError(msg)
    spec = SCENARIOS[which]
    if mpc is None:
        mpc = TrajectoryMpc(config or scenario_config(), solver=solver)
    mpc.reset()
    cfg = mpc.config
    steps = round(spec.duration_s / cfg.ts_s)
    x = np.asarray(spec.x0, dtype=float)
    xs, us, fov, results = [x], [], [target_in_fov(x, spec.p_vis_m, cfg)], []
    wall0 = time.perf_counter()
    for k in range(steps):
        t = k * cfg.ts_s
        params = mpc.params_for_goal(x, spec.goal(t), spec.yaw_ref(x), spec.p_vis_m, spec.c_lock(x),
                                     spec.z_safe_m, spec.obstacles)
        res = mpc.solve(x, params, t)
        x = mpc.step_model(x, res.u)
        xs.append(x)
        us.append(res.u)
        fov.append(target_in_fov(x, spec.p_vis_m, cfg))
        results.append(res)
    return ScenarioRun(spec, cfg, mpc.solver_name, np.arange(steps, dtype=np.float64) * cfg.ts_s, np.array(xs), np.array(us),
                       np.array(fov), results, time.perf_counter() - wall0)


def main(opts: ScenarioOptions) -> int:
    """``aerograsp scenario {1,2,3}``: 0 when the acceptance checks pass, else 1 (2: not an MPC scenario)."""
    if opts.which not in SCENARIOS:
        print(f"scenario: must be one of {sorted(SCENARIOS)} (got {opts.which!r})", file=sys.stderr)
        return ExitCode.BAD_INPUT
    which = opts.which
    run = run_scenario(which, solver=opts.solver)
    summary = run.summary()
    if opts.summary is not None:
        opts.summary.write_text(json.dumps(summary, indent=2) + "\n")
    if opts.plot is not None:
        plot_run(run, opts.plot)
    sm = summary["mpc_solve_ms"]
    print(f"scenario {which} ({summary['solver']}): final error {summary['final_position_error_m']:.3f} m, "
          f"target in FoV {100 * summary['target_in_fov_fraction']:.0f} %, "
          f"solve p50/p99/max {sm['p50']:.2f}/{sm['p99']:.2f}/{sm['max']:.2f} ms")
    for name, ok in summary["checks"].items():
        print(f"  {'ok  ' if ok else 'FAIL'} {name}")
    return ExitCode.OK if summary["accepted"] else ExitCode.FAILED
