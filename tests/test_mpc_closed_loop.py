"""The MPC in closed loop with its model: the paper's scenarios, PANOC vs IPOPT, warm start, status.

One compiled PANOC problem (N = 26, N_o = 2) is shared by every test here (session fixture); on an
empty cache the first use compiles it (about 10-30 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gcs.mpc import MpcConfig, SolverOptions, TrajectoryMpc, cache_dir
from gcs.mpc.ocp import euler_step
from scenarios.mpc import SCENARIOS, ScenarioRun, main, run_scenario, scenario_config
from scenarios.options import ScenarioOptions

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session", name="panoc")
def fixture_panoc() -> TrajectoryMpc:
    return TrajectoryMpc(scenario_config(), solver="panoc")


@pytest.fixture(scope="session", name="runs")
def fixture_runs(panoc: TrajectoryMpc) -> dict[str, ScenarioRun]:
    return {w: run_scenario(w, mpc=panoc) for w in ("1", "2", "3")}


class TestScenarios:
    def test_that_scenario_3_lands_on_the_target_and_stays_high_until_close(self, runs: dict) -> None:
        run = runs["3"]
        s = run.summary()
        assert s["final_position_error_m"] < 0.05
        xs = run.states
        d_xy = np.hypot(xs[:, 0] + 1.5, xs[:, 1])
        assert xs[d_xy > 0.3, 2].min() >= 0.45
        assert d_xy[-1] < 0.05 and xs[-1, 2] < 0.05  # descended near-vertically onto it

    def test_that_scenario_1_avoids_the_obstacle_and_keeps_the_target_in_view(self, runs: dict) -> None:
        run = runs["1"]
        o = SCENARIOS["1"].obstacles[0]
        assert min(o.value(x[0], x[1]) for x in run.states) > 1.0
        assert np.mean(run.in_fov) >= 0.9
        radius = np.hypot(run.states[:, 0], run.states[:, 1])
        t = np.arange(len(radius)) * 0.1
        assert radius[(t > 10) & (t < 14)].min() < 1.8  # it leaves the circle to pass o1

    def test_that_scenario_2_turns_to_regain_the_target(self, runs: dict) -> None:
        run = runs["2"]
        assert not run.in_fov[0]
        first = int(np.argmax(run.in_fov))
        assert run.in_fov[first:].mean() >= 0.95
        yaw_turn = abs(run.states[first, 3] - run.states[0, 3])
        assert yaw_turn > np.radians(90.0)

    def test_that_every_closed_loop_solve_converged(self, runs: dict) -> None:
        for run in runs.values():
            assert all(r.status == "converged" for r in run.results), run.spec.name

    def test_that_panoc_and_ipopt_agree_on_scenario_3_within_1_cm(self, runs: dict) -> None:
        ipopt = run_scenario("3", solver="ipopt")
        dev = np.abs(ipopt.states[:, :3] - runs["3"].states[:, :3]).max()
        assert dev < 0.01

    def test_that_the_cli_hook_writes_the_summary_contract_and_a_plot(self, panoc: TrajectoryMpc,
                                                                      tmp_path: Path) -> None:
        opts = ScenarioOptions(which="3", summary=tmp_path / "s.json", plot=tmp_path / "s.png", solver="panoc")
        assert main(opts) == 0
        s = json.loads((tmp_path / "s.json").read_text())
        for key in ("scenario", "final_position_error_m", "final_yaw_error_rad", "target_in_fov_fraction",
                    "min_obstacle_clearance_m", "min_altitude_outside_funnel_m", "mpc_solve_ms", "solver"):
            assert key in s
        assert set(s["mpc_solve_ms"]) >= {"p50", "p99", "max"}
        assert s["scenario"] == "3" and s["solver"] == "panoc"
        assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


class TestSolve:
    def test_that_warm_start_needs_fewer_iterations_than_cold(self, panoc: TrajectoryMpc, runs: dict) -> None:
        for which in ("1", "3"):
            run, spec = runs[which], SCENARIOS[which]
            warm = [r.iterations for r in run.results]
            cold = []
            for k, x in enumerate(run.states[:-1]):
                params = panoc.params_for_goal(x, spec.goal(k * 0.1), spec.yaw_ref(x), spec.p_vis_m,
                                               spec.c_lock(x), spec.z_safe_m, spec.obstacles)
                panoc.reset()
                res = panoc.solve(x, params, k * 0.1)
                assert not res.warm_started
                cold.append(res.iterations)
            assert all(r.warm_started for r in run.results[1:])
            assert np.mean(warm) < np.mean(cold), (which, np.mean(warm), np.mean(cold))

    def test_that_the_result_holds_the_plan_and_its_predicted_states(self, panoc: TrajectoryMpc) -> None:
        spec = SCENARIOS["3"]
        x0 = np.array(spec.x0)
        panoc.reset()
        params = panoc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5)
        res = panoc.solve(x0, params, 0.0)
        assert res.U.shape == (26, 4) and res.X.shape == (27, 8)
        assert np.array_equal(res.u, res.U[0])
        assert np.allclose(res.X[0], x0)
        x1 = np.array(euler_step(x0, res.U[0], panoc.config)).ravel()
        assert np.allclose(res.X[1], x1)
        assert np.all(np.abs(res.U[:, :3]) <= 1.0 + 1e-12) and np.all(np.abs(res.U[:, 3]) <= 1.0 + 1e-12)
        assert res.cost == pytest.approx(float(panoc.ocp.cost_fn(res.U.ravel(), np.r_[x0, params.z_vector(2)])))

    def test_that_the_warm_start_is_the_previous_plan_shifted_by_elapsed_time(self, panoc: TrajectoryMpc) -> None:
        spec = SCENARIOS["1"]
        x0 = np.array(spec.x0)
        panoc.reset()
        params = panoc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5, spec.obstacles)
        res = panoc.solve(x0, params, 5.0)
        guess, warm = panoc.initial_guess(5.1)
        assert warm
        assert np.allclose(guess.reshape(26, 4)[:-1], res.U[1:])
        assert np.allclose(guess.reshape(26, 4)[-1], res.U[-1])
        half, _ = panoc.initial_guess(5.05)
        assert np.allclose(half.reshape(26, 4)[0], 0.5 * (res.U[0] + res.U[1]))
        assert not panoc.initial_guess(4.9)[1]  # time went backwards: cold
        assert not panoc.initial_guess(5.0 + 2.7)[1]  # beyond the horizon: cold

    @pytest.mark.parametrize("which", ["1", "2", "3"])
    def test_that_a_cold_start_straight_at_the_carrot_takes_fewer_iterations_to_the_same_plan(
            self, panoc: TrajectoryMpc, which: str) -> None:
        spec = SCENARIOS[which]
        x0 = np.array(spec.x0)
        params = panoc.params_for_goal(x0, spec.goal(0.0), spec.yaw_ref(x0), spec.p_vis_m, spec.c_lock(x0),
                                       spec.z_safe_m, spec.obstacles)
        panoc.reset()
        guess, warm = panoc.initial_guess(0.0, x0, params)
        assert not warm and np.array_equal(guess, panoc.straight_guess(x0, params))
        dx, dy, dz = np.asarray(params.p_ref_m) - x0[:3]
        c, s = np.cos(x0[3]), np.sin(x0[3])
        d_body = np.array([c * dx + s * dy, -s * dx + c * dy, dz])
        u = guess.reshape(26, 4)
        assert np.allclose(u[:, 3], 0.0) and np.all(u[1:, :3] @ d_body > 0)  # towards the carrot, no yaw rate
        p = np.r_[x0, params.z_vector(2)]
        straight, zeros = panoc._backend.solve(guess, p), panoc._backend.solve(np.zeros(4 * 26), p)
        assert straight.status == zeros.status == "converged"
        assert straight.iterations <= zeros.iterations
        assert np.abs(straight.u - zeros.u).max() < 1e-3  # the same plan to the solver's tolerance

    @pytest.mark.parametrize("solver", ["panoc", "ipopt"])
    def test_that_an_iteration_cap_is_reported_as_capped(self, solver: str, panoc: TrajectoryMpc) -> None:
        cfg = scenario_config().model_copy(
            update={"solver": SolverOptions(panoc_max_iter=1, ipopt_max_iter=1, max_time_s=1.0)})
        mpc = TrajectoryMpc(cfg, solver=solver)  # same formulation: PANOC loads the cached build
        spec = SCENARIOS["3"]
        x0 = np.array(spec.x0)
        params = mpc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5, spec.obstacles)
        res = mpc.solve(x0, params, 0.0)
        assert res.status == "capped", res.detail
        assert res.ok and np.all(np.isfinite(res.u))

    @pytest.mark.parametrize("solver", ["panoc", "ipopt"])
    def test_that_a_non_finite_cost_is_reported_as_failed_with_a_hover_command(
            self, solver: str, panoc: TrajectoryMpc) -> None:
        mpc = panoc if solver == "panoc" else TrajectoryMpc(scenario_config(), solver="ipopt")
        spec = SCENARIOS["3"]
        x0 = np.array(spec.x0)
        mpc.reset()
        good = mpc.solve(x0, mpc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5), 0.0)
        assert good.status == "converged"
        # A finite but absurd target overflows the perception cost to inf/NaN.
        bad = mpc.solve(x0, mpc.params_for_goal(x0, spec.goal(0.0), 0.0, (1e308, 0.0, 0.0), 1.0, 0.5), 0.1)
        assert (bad.status, bad.ok) == ("failed", False), bad.detail
        assert np.array_equal(bad.u, np.zeros(4)) and np.isnan(bad.cost)
        assert not mpc.initial_guess(0.2)[1]  # the failed plan is not reused as a warm start

    def test_that_a_time_cap_is_reported_as_capped(self) -> None:
        cfg = scenario_config().model_copy(update={"solver": SolverOptions(max_time_s=1e-6)})
        mpc = TrajectoryMpc(cfg, solver="panoc")
        spec = SCENARIOS["3"]
        x0 = np.array(spec.x0)
        params = mpc.params_for_goal(x0, spec.goal(0.0), 0.0, spec.p_vis_m, 1.0, 0.5, spec.obstacles)
        res = mpc.solve(x0, params, 0.0)
        assert (res.status, res.detail) == ("capped", "max_time")

    def test_that_the_compiled_problem_lives_in_the_cache_under_its_formulation_hash(
            self, panoc: TrajectoryMpc, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
        folder = cache_dir() / "mpc" / panoc.ocp.name
        assert panoc.ocp.formulation_hash[:16] in folder.name
        assert folder.is_dir() and (folder / "alpaqa").is_dir()
        monkeypatch.setenv("AEROGRASP_CACHE_DIR", str(tmp_path))
        assert cache_dir() == tmp_path

    def test_that_an_unknown_solver_is_rejected_by_name(self) -> None:
        with pytest.raises(ValueError, match="'qp'"):
            TrajectoryMpc(MpcConfig(horizon=3, n_obstacles=0), solver="qp")
