"""The multiple-shooting baselines (IPOPT and fatrop on ocp_ms): same OCP, same closed loop as PANOC."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from gcs.mpc import SolverOptions, TrajectoryMpc
from gcs.mpc.ocp_ms import build_ms_ocp
from scenarios.mpc import SCENARIOS, run_scenario, scenario_config

pytestmark = pytest.mark.slow


def test_that_the_start_guess_satisfies_the_shooting_constraints() -> None:
    mpc = TrajectoryMpc(scenario_config(), solver="fatrop_ms")
    ms = build_ms_ocp(mpc.ocp)
    spec = SCENARIOS["3"]
    x0 = np.array(spec.x0)
    from gcs.mpc.params import pack_params

    p = pack_params(x0, mpc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5), 2)
    u0 = np.random.default_rng(1).uniform(-1.0, 1.0, mpc.ocp.n_u)
    w0 = ms.guess(u0, p)
    g = cs.Function("g", [ms.nlp["x"], ms.nlp["p"]], [ms.nlp["g"]])
    assert np.abs(g(w0, p).full()).max() < 1e-12
    assert np.array_equal(w0[ms.u_index], u0)
    f_ms = float(cs.Function("f", [ms.nlp["x"], ms.nlp["p"]], [ms.nlp["f"]])(w0, p))
    assert f_ms == pytest.approx(float(mpc.ocp.cost_fn(u0, p)), rel=1e-12)  # the same cost as single shooting


@pytest.mark.parametrize("solver", ["fatrop_ms", "ipopt_ms"])
def test_that_the_multiple_shooting_closed_loop_is_panocs_within_1e_4_m(solver: str) -> None:
    panoc = run_scenario("3", solver="panoc")
    other = run_scenario("3", solver=solver)
    assert all(r.status == "converged" for r in other.results)
    assert np.abs(other.states[:, :3] - panoc.states[:, :3]).max() < 1e-4
    assert np.isfinite([r.solve_cpu_s for r in other.results]).all()


@pytest.mark.parametrize("solver", ["fatrop_ms", "ipopt_ms"])
def test_that_an_iteration_cap_is_reported_as_capped(solver: str) -> None:
    cfg = scenario_config().model_copy(update={"solver": SolverOptions(ipopt_max_iter=1, max_time_s=1.0)})
    mpc = TrajectoryMpc(cfg, solver=solver)
    spec = SCENARIOS["3"]
    x0 = np.array(spec.x0)
    res = mpc.solve(x0, mpc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5), 0.0)
    assert res.status == "capped", res.detail
    assert np.all(np.isfinite(res.u)) and np.all(np.abs(res.u) <= 1.0 + 1e-9)
