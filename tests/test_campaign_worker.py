"""Warm campaign workers (`gcs.campaign.worker`, `gcs.campaign.pool`): the protocol, time-out and crash
isolation, and that a warm run gives the summary a fresh `python -m gcs run` gives at the same seed."""

from __future__ import annotations

import argparse
import io
import json
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs.campaign import worker
from gcs.campaign.args import CampaignOptions, add_arguments
from gcs.campaign.budget import START_UP_S, describe_timeouts, flight_budget_s, run_timeout_s
from gcs.campaign.commands import plan_tasks
from gcs.campaign.pool import WarmWorker, WorkerPool
from gcs.campaign.runner import RunTask, fly_one, stop_all_flights
from gcs.campaign.spec import check_specs, parse_vary
from gcs.composition import sim_config

MISSION = Path(__file__).parent / "data" / "missions" / "campaign_short.yaml"
VALIDATE = ["validate", str(MISSION)]  # a quick command through the same entry point as `run`
# waits for a heartbeat that never comes (10 s), on an ephemeral port: a hang for a short time-out
HANG = ["run", str(MISSION), "--connect", "udpin:127.0.0.1:0", "--camera", "none"]
WALL_KEYS = {"wall_time_s", "mpc_solve_ms", "log_dir"}  # what the wall clock measures, where the log went


# ------------------------------------------------------------------ the worker's side, in this process

def _stderr_on_fd_2(monkeypatch: pytest.MonkeyPatch) -> None:
    """sys.stderr writing to fd 2, as in a worker (pytest swaps in its capture object at each test's call)."""
    monkeypatch.setattr("sys.stderr", open(2, "w", closefd=False, buffering=1))  # noqa: SIM115


def test_serve_replies_one_line_per_task_and_sends_the_runs_stderr_to_its_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def fake_main(argv: list[str]) -> int:
        os.write(2, f"flying {argv[1]}\n".encode())  # fd level: C libraries' output lands there too
        return int(argv[1])

    monkeypatch.setattr("gcs.cli.main", fake_main)
    tasks = io.StringIO("".join(json.dumps({"argv": ["run", str(code)], "stderr": str(tmp_path / f"{code}.txt")}) + "\n"
                                for code in (0, 1, 3)))
    replies = io.StringIO()
    assert worker.serve(tasks, replies) == 0
    assert [json.loads(line) for line in replies.getvalue().splitlines()] == [
        {"exit_code": c, "recycle": False} for c in (0, 1, 3)]
    assert (tmp_path / "3.txt").read_text() == "flying 3\n"


def test_a_run_that_raises_is_code_1_with_its_traceback_and_ends_the_worker(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(argv: list[str]) -> int:
        raise RuntimeError("the flight broke")

    monkeypatch.setattr("gcs.cli.main", broken)
    _stderr_on_fd_2(monkeypatch)
    line = json.dumps({"argv": ["run"], "stderr": str(tmp_path / "err.txt")}) + "\n"
    replies = io.StringIO()
    worker.serve(io.StringIO(line * 2), replies)  # the second task is never read: the worker ends
    assert [json.loads(x) for x in replies.getvalue().splitlines()] == [{"exit_code": 1, "recycle": True}]
    assert "RuntimeError: the flight broke" in (tmp_path / "err.txt").read_text()


def test_system_exit_codes_are_those_of_the_interpreter(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _stderr_on_fd_2(monkeypatch)
    for raised, code in ((None, 0), (2, 2), ("usage text", 1)):
        def exits(argv: list[str], raised: object = raised) -> int:
            raise SystemExit(raised)

        monkeypatch.setattr("gcs.cli.main", exits)
        assert worker.fly_in_process(["run"], tmp_path / "e.txt") == (code, False)
    assert "usage text" in (tmp_path / "e.txt").read_text()


# ------------------------------------------------------------------ worker processes

def test_a_worker_flies_run_after_run_in_one_process(tmp_path: Path) -> None:
    w = WarmWorker()
    try:
        assert w.fly(VALIDATE, tmp_path / "a.txt", 120).exit_code == 0
        pid = w.pid
        assert w.fly(["run"], tmp_path / "b.txt", 60).exit_code == 2  # usage error: exit 2, as from the CLI
        assert "the following arguments are required" in (tmp_path / "b.txt").read_text()
        assert w.fly(VALIDATE, tmp_path / "c.txt", 60).exit_code == 0 and w.pid == pid
    finally:
        w.close()
    assert w.pid is None


def test_a_run_over_its_time_out_kills_the_worker_and_the_next_run_gets_a_new_one(tmp_path: Path) -> None:
    w = WarmWorker()
    try:
        assert w.fly(VALIDATE, tmp_path / "a.txt", 120).exit_code == 0
        first = w.pid
        t0 = time.monotonic()
        hung = w.fly(HANG, tmp_path / "b.txt", 2.0)
        assert time.monotonic() - t0 < 8.0
        assert hung.exit_code == -signal.SIGKILL and hung.note == "run exceeded 2 s and was killed"
        assert w.pid is None
        assert w.fly(VALIDATE, tmp_path / "c.txt", 120).exit_code == 0
        assert w.pid is not None and w.pid != first
    finally:
        w.close()


def test_a_worker_that_dies_flying_is_recorded_with_its_exit_code(tmp_path: Path) -> None:
    w = WarmWorker()
    try:
        assert w.fly(VALIDATE, tmp_path / "a.txt", 120).exit_code == 0
        pid = w.pid
        assert pid is not None
        threading.Timer(1.0, os.kill, (pid, signal.SIGSEGV)).start()  # a crash mid-flight
        crashed = w.fly(HANG, tmp_path / "b.txt", 60)
        assert crashed.exit_code == -signal.SIGSEGV and f"exit code {-signal.SIGSEGV}" in crashed.note
        assert w.fly(VALIDATE, tmp_path / "c.txt", 120).exit_code == 0 and w.pid not in (None, pid)
    finally:
        w.close()


def test_stopping_the_campaign_reaches_idle_and_flying_workers(tmp_path: Path) -> None:
    pool = WorkerPool()
    try:
        pool.fly(VALIDATE, tmp_path / "a.txt", 120)  # one idle worker
        results: list[Any] = []
        flying = threading.Thread(target=lambda: results.append(pool.fly(HANG, tmp_path / "b.txt", 60)))
        flying.start()  # the idle one takes it: start a second flight beside it for a second worker
        second = threading.Thread(target=lambda: results.append(pool.fly(HANG, tmp_path / "c.txt", 60)))
        second.start()
        time.sleep(1.0)
        assert stop_all_flights() == pool.size == 2
        flying.join(10)
        second.join(10)
        assert sorted(r.exit_code for r in results) == [-signal.SIGTERM] * 2
    finally:
        pool.close()


# ------------------------------------------------------------------ same seed, same summary

def _task(tmp_path: Path, name: str, seed: int) -> RunTask:
    mission = yaml.safe_load(MISSION.read_text(encoding="utf-8"))
    return RunTask(index=0, seed=seed, params={}, mission=mission, run_dir=str(tmp_path / name), timeout_s=600)


def _comparable(summary: dict[str, Any] | None) -> dict[str, Any]:
    assert summary is not None
    return {k: v for k, v in summary.items() if k not in WALL_KEYS}


@pytest.mark.slow
def test_a_warm_run_gives_the_summary_of_a_fresh_process_at_the_same_seed(tmp_path: Path) -> None:
    # three flights of ~20 s: the fresh one beside the warm ones (one each on the two cores); the warm
    # worker flies another seed first, so state one run leaves behind would show in the second
    fresh: list[Any] = []
    alone = threading.Thread(target=lambda: fresh.append(fly_one(_task(tmp_path, "fresh", 0))))
    alone.start()
    w = WarmWorker()
    try:
        warm = [fly_one(_task(tmp_path, f"warm_seed_{s}", s), w.fly) for s in (1, 0)]
        pid = w.pid
    finally:
        w.close()
        alone.join(600)
    (f,) = fresh
    assert pid is not None
    assert f.exit_code == 0 and f.summary is not None and f.summary["success"], f.stderr_tail
    assert [r.exit_code for r in warm] == [0, 0], [r.stderr_tail for r in warm]
    assert _comparable(warm[1].summary) == _comparable(f.summary)
    assert _comparable(warm[0].summary) != _comparable(f.summary)  # another seed flies another flight
    assert "preflight:" in warm[1].stderr_tail and (Path(warm[1].run_dir) / "summary.json").is_file()


# ------------------------------------------------------------------ the default run time-out

def test_the_default_run_time_out_is_the_missions_time_budget_plus_start_up(tmp_path: Path) -> None:
    # defaults: preflight 20 + takeoff 30 + 2 attempts x (approach 180 + search 20 + 60 + 3 x contact 30)
    # + 2 x transit 180 + land 40
    assert flight_budget_s({}) == 1150.0
    assert flight_budget_s({"timeouts": {"search_s": 8.0}, "grasp": {"max_attempts": 1}}) == 1150.0 - 350.0 - 12.0
    assert run_timeout_s({}) == 1150.0 + START_UP_S
    specs = [parse_vary("timeouts.land_s=uniform:40:80")]
    data, effective = check_specs(MISSION, specs, sim_config)
    tasks = plan_tasks(data, effective, specs, 0, 3, tmp_path, set(), False, None, sim_config)
    assert [t.timeout_s for t in tasks] == [run_timeout_s(t.mission) for t in tasks]
    assert len({t.timeout_s for t in tasks}) == 3  # each run's own budget
    assert {t.timeout_s for t in plan_tasks(data, effective, specs, 0, 3, tmp_path, set(), False, 90.0)} == {90.0}
    assert describe_timeouts([1186.0], explicit=False).startswith("run time-out: 1186 s (the mission's time budget")
    assert describe_timeouts([90.0, 90.0], explicit=True) == "run time-out: 90 s (--run-timeout)"


def test_run_timeout_and_fresh_process_on_the_command_line(tmp_path: Path) -> None:
    p = argparse.ArgumentParser()
    add_arguments(p)
    base = [str(MISSION), "--runs", "1", "--out", str(tmp_path)]
    default = CampaignOptions.from_namespace(p.parse_args(base))
    assert default.run_timeout_s is None and not default.fresh_process
    given = CampaignOptions.from_namespace(p.parse_args([*base, "--run-timeout", "90", "--fresh-process"]))
    assert given.run_timeout_s == 90.0 and given.fresh_process
    for bad in ("0", "-5", "inf", "x"):
        with pytest.raises(SystemExit):
            p.parse_args([*base, "--run-timeout", bad])
