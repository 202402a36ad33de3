"""Campaigns that fly: local engine (2 workers), local Ray, kill + resume, same seed -> same row.

Every flight is a real `aerograsp run` of a short mission on the bundled simulator in lockstep
(~15 s wall each), so these are slow; they fly 8-10 flights in all.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

MISSION = Path(__file__).parent / "data" / "missions" / "campaign_short.yaml"
CAMPAIGN = [sys.executable, "-m", "gcs", "campaign"]  # `aerograsp campaign`
VARY = ["--vary", "sim.payload.position_m=disk:0.2@payload.position_m",
        "--vary", "sim.load_cell.noise_std_n=uniform:0.01:0.05"]
CONTRACT_COLUMNS = {"seed", "params_json", "exit_code", "success", "abort_kind", "aborted_reason", "summary_json",
                    "wall_s"}
# What a re-flown run must reproduce: everything, exactly (DESIGN.md: a simulated run is deterministic and
# its outcome does not depend on machine speed; here the first flight shared 2 workers, the re-flight ran
# alone), except what the wall clock measures and where the log went.
WALL_KEYS = {"wall_time_s", "mpc_solve_ms", "log_dir"}
OUTCOME = ("success", "grasped", "delivered", "aborted_reason", "abort_kind", "collisions")
FIGURES = ("mission_time_s", "payload_final_error_m", "min_obstacle_clearance_m", "contact_force_mean_n",
           "contact_force_max_n", "payload_mass_estimate_kg", "payload_prior_error_m")

pytestmark = pytest.mark.slow


def _campaign(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CAMPAIGN, str(MISSION), *VARY, *args], capture_output=True, text=True,
                          timeout=timeout, check=False)


def _rows(db: Path) -> list[dict[str, Any]]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        return [dict(r) for r in con.execute("SELECT * FROM runs ORDER BY seed")]
    finally:
        con.close()


def _outcome(row: dict[str, Any]) -> dict[str, Any]:
    summary = json.loads(row["summary_json"])
    return {**{k: summary.get(k) for k in OUTCOME}, "phases": [p["name"] for p in summary.get("phases", [])]}


def _figures(row: dict[str, Any]) -> dict[str, Any]:
    summary = json.loads(row["summary_json"])
    return {k: summary.get(k) for k in FIGURES}


@pytest.fixture(scope="module")
def four_runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("campaign") / "c4"
    proc = _campaign("--runs", "4", "--workers", "2", "--seed", "0", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "runs per core-hour" in proc.stdout
    assert "run time-out: 1186 s (the mission's time budget" in proc.stdout  # gcs.campaign.budget
    return out


def test_a_local_campaign_stores_every_run_and_writes_the_report(four_runs: Path) -> None:
    rows = _rows(four_runs / "campaign.sqlite")
    assert [r["seed"] for r in rows] == [0, 1, 2, 3]
    assert CONTRACT_COLUMNS <= set(rows[0])
    for r in rows:
        summary = json.loads(r["summary_json"])
        assert r["exit_code"] in (0, 1) and bool(r["success"]) == bool(summary["success"])
        params = json.loads(r["params_json"])
        assert set(params) == {"sim.payload.position_m", "sim.load_cell.noise_std_n"}
        run_dir = Path(r["run_dir"])
        assert (run_dir / "mission.yaml").is_file() and (run_dir / "summary.json").is_file()
        assert not (run_dir / "log").exists()  # pruned without --keep-logs
        assert f"--seed {r['seed']}" in (run_dir / "mission.yaml").read_text()
    report = (four_runs / "report.md").read_text()
    assert "Wilson" in report and f"{sum(r['success'] for r in rows)}/4" in report
    pngs = {p.name for p in (four_runs / "report").glob("*.png")}
    assert {"success.png", "param_0_sim_payload_position_m.png", "param_1_sim_load_cell_noise_std_n.png"} <= pngs


def test_the_same_seed_gives_the_same_row(four_runs: Path, tmp_path: Path) -> None:
    # a campaign starting at seed 2 draws and flies exactly run 2 of the first one, alone, in a fresh process
    # (the first flew it in a warm worker, after other runs)
    proc = _campaign("--runs", "1", "--workers", "1", "--seed", "2", "--fresh-process", "--out", str(tmp_path / "c1"))
    assert proc.returncode == 0, proc.stderr
    (alone,) = _rows(tmp_path / "c1" / "campaign.sqlite")
    first = next(r for r in _rows(four_runs / "campaign.sqlite") if r["seed"] == 2)
    assert json.loads(alone["params_json"]) == json.loads(first["params_json"])
    assert (alone["exit_code"], alone["success"], alone["abort_kind"]) == \
        (first["exit_code"], first["success"], first["abort_kind"])
    assert _outcome(alone) == _outcome(first)
    assert _figures(alone) == _figures(first)
    a, b = json.loads(alone["summary_json"]), json.loads(first["summary_json"])
    assert {k: v for k, v in a.items() if k not in WALL_KEYS} == {k: v for k, v in b.items() if k not in WALL_KEYS}


def test_a_killed_campaign_resumes_without_re_flying_finished_runs(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    db = out / "campaign.sqlite"
    proc = subprocess.Popen([*CAMPAIGN, str(MISSION), *VARY, "--runs", "3", "--workers", "1", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while not (db.exists() and _rows(db)):
            assert proc.poll() is None, "the campaign ended before its first run finished"
            assert time.monotonic() < deadline, "no run finished in 300 s"
            time.sleep(0.5)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its flight, without warning
        proc.wait()
    (first,) = _rows(db)
    assert first["seed"] == 0
    resumed = _campaign("--runs", "2", "--workers", "1", "--out", str(out), "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert "1 run(s) already finished, 1 to fly" in resumed.stderr
    rows = _rows(db)
    assert [r["seed"] for r in rows] == [0, 1]
    assert rows[0] == first  # untouched: not flown again
    again = _campaign("--runs", "2", "--out", str(out))
    assert again.returncode == 2 and "--resume" in again.stderr


def test_a_campaign_on_a_local_ray_stores_the_runs_and_the_report(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    proc = _campaign("--runs", "2", "--workers", "2", "--engine", "ray", "--seed", "5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = _rows(out / "campaign.sqlite")
    assert [r["seed"] for r in rows] == [5, 6] and all(r["summary_json"] for r in rows)
    assert (out / "report.md").is_file() and (out / "report" / "success.png").is_file()


def _flights_of(out: Path) -> list[int]:
    """pids of `gcs run` processes flying a mission under ``out`` and of ``out``'s warm workers (from /proc)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if (b"run" in cmd or b"gcs.campaign.worker" in cmd) and any(str(out).encode() in c for c in cmd):
            pids.append(int(proc.name))
    return pids


def test_sigterm_stops_the_flights_and_exits_1(tmp_path: Path) -> None:
    out = tmp_path / "term"
    proc = subprocess.Popen([*CAMPAIGN, str(MISSION), *VARY, "--runs", "2", "--workers", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(_flights_of(out)) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "the flights did not start"
        time.sleep(0.2)
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "interrupted" in err and "--resume" in err
    assert _flights_of(out) == []
    assert _rows(out / "campaign.sqlite") == []
