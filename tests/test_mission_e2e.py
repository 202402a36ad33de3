"""Issue 7 acceptance: whole missions flown by `aerograsp run` on the bundled simulator (lockstep).

Each test runs the real CLI in a subprocess: pybullet physics, the PX4-like autopilot over UDP, the
rendered camera over TCP, PANOC MPC, force control, perception and the mission FSM. Slow by nature.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
GARAGE = ROOT / "missions" / "parking_garage.yaml"
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"

pytestmark = pytest.mark.slow


def _fly(tmp: Path, mission: Path | dict[str, Any], *extra: str, name: str = "run") -> tuple[int, dict[str, Any], Path, str]:
    """Run `aerograsp run` and return (exit code, summary, log dir, stderr)."""
    if isinstance(mission, dict):
        path = tmp / f"{name}.yaml"
        path.write_text(yaml.safe_dump(mission, sort_keys=False))
        mission = path
    log_dir = tmp / f"{name}-log"
    summary = tmp / f"{name}-summary.json"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(mission), "--log-dir", str(log_dir),
                           "--summary", str(summary), *extra], capture_output=True, text=True, timeout=900, cwd=ROOT, check=False)
    data = json.loads(summary.read_text()) if summary.is_file() else {}
    return proc.returncode, data, log_dir, proc.stderr


def _load(path: Path) -> dict[str, Any]:
    return yaml.safe_load(path.read_text())


@pytest.fixture(name="garage_run", scope="module")
def fixture_garage_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path, str]:
    return _fly(tmp_path_factory.mktemp("garage"), GARAGE, "--seed", "3", name="garage")


class TestMissionEndToEnd:
    def test_that_the_parking_garage_mission_meets_the_acceptance_bounds(self, garage_run: tuple) -> None:
        rc, s, log_dir, err = garage_run
        assert rc == 0, err[-2000:]
        assert s["success"] and s["grasped"] and s["delivered"] and s["aborted_reason"] is None
        assert s["payload_final_error_m"] <= 0.3
        assert s["collisions"] == 0
        assert s["min_obstacle_clearance_m"] > 0.1
        assert abs(s["contact_force_mean_n"] - 2.0) <= 0.2
        # the impact: the membrane's damping (40 N s/m) at up to the 0.15 m/s contact speed allowed below
        assert s["contact_force_max_n"] <= 6.0
        assert s["contact_speed_m_s"] <= 0.15
        assert abs(s["payload_mass_estimate_kg"] - 0.2) <= 0.02
        names = [p["name"] for p in s["phases"]]
        assert names == ["preflight", "takeoff", "approach", "descend", "contact", "close", "lift", "transit",
                         "release", "return", "land", "done"]
        assert s["mission_time_s"] < 240.0  # "at most a few minutes of vehicle time"
        assert s["first_detection_t_s"] is not None and s["payload_estimate_error_m"] < 0.1

    def test_that_the_log_is_complete_and_the_tlog_reads_with_mavutil(self, garage_run: tuple) -> None:
        from pymavlink import mavutil

        from gcs.flightlog import read_signals
        from gcs.link import use_dialect_in_mavutil

        _, s, log_dir, _ = garage_run
        for name in ("flight.tlog", "signals.csv", "summary.json", "mission.yaml", "path.png", "velocities.png",
                     "force.png", "position.png"):
            assert (log_dir / name).is_file(), name
        assert json.loads((log_dir / "summary.json").read_text()) == s
        sig = read_signals(log_dir / "signals.csv")
        assert sig["t_s"][-1] == pytest.approx(s["mission_time_s"], abs=0.05)
        use_dialect_in_mavutil()
        mlog = mavutil.mavlink_connection(str(log_dir / "flight.tlog"))
        seen: dict[str, int] = {}
        while (m := mlog.recv_match()) is not None:
            seen[m.get_type()] = seen.get(m.get_type(), 0) + 1
        for t in ("HEARTBEAT", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET",
                  "UG_GRIPPER_STATUS", "UG_GRIPPER_COMMAND", "COMMAND_ACK"):
            assert seen.get(t, 0) > 0, t

    def test_that_a_payload_0p4_m_off_the_estimate_is_still_delivered(self, tmp_path: Path) -> None:
        m = _load(GARAGE)
        ex, ey, _ = m["payload"]["position_m"]
        m["sim"]["payload"]["position_m"] = [ex - 0.4, ey, 0.0]  # still between the truck and the pillar
        rc, s, _, err = _fly(tmp_path, m, name="offset")
        assert s["payload_prior_error_m"] == pytest.approx(0.4, abs=1e-3)
        assert rc == 0, err[-2000:]
        assert s["success"] and s["payload_final_error_m"] <= 0.3 and s["collisions"] == 0
        # the camera refined the estimate (0.4 m off the prior) to within EKF2's bias on `px4` (3 cm per
        # axis, drifting: the GCS's world estimate is on the vehicle's estimate, the truth is not)
        assert s["payload_estimate_error_m"] < 0.15

    def test_that_two_lockstep_runs_with_one_seed_give_identical_summaries(self, tmp_path: Path) -> None:
        rc1, s1, _, err = _fly(tmp_path, SHORT, "--seed", "5", "--no-plots", name="a")
        rc2, s2, _, _ = _fly(tmp_path, SHORT, "--seed", "5", "--no-plots", name="b")
        assert rc1 == rc2 == 0, err[-2000:]
        wall = {"wall_time_s", "mpc_solve_ms", "log_dir"}  # wall-clock measurements and paths
        assert {k: v for k, v in s1.items() if k not in wall} == {k: v for k, v in s2.items() if k not in wall}

    @pytest.mark.parametrize("n", [1, 2, 3])
    def test_that_the_paper_scenario_missions_fly(self, tmp_path: Path, n: int) -> None:
        rc, s, _, err = _fly(tmp_path, ROOT / "missions" / f"scenario{n}.yaml", "--no-plots", name=f"s{n}")
        assert rc == 0, err[-2000:]
        assert s["success"] and s["collisions"] == 0 and s["payload_final_error_m"] <= 0.3


class TestMissionAbortPaths:
    def test_that_a_link_drop_mid_flight_ends_our_control_and_reports_the_unknown_state(self, tmp_path: Path) -> None:
        m = _load(SHORT)
        m["sim"]["faults"] = {"link_drop_start_s": 7.0, "link_drop_duration_s": 5.0}
        rc, s, log_dir, _ = _fly(tmp_path, m, "--no-plots", name="drop")
        assert rc == 3
        assert not s["success"] and s["aborted_reason"].startswith("link lost")
        # the vehicle's reaction (PX4's offboard-loss failsafe) happens out of sight: unknown, not stale
        # (tests/test_realtime_connect.py watches it from a second client once the link is back)
        assert s["final_mode"] is None and s["armed_at_end"] is None
        # EXTERNAL, or the Position mode PX4's offboard-loss failsafe hands the RC pilot on `px4` when its
        # heartbeat arrives as the link comes back, before the GCS has closed
        assert s["last_seen_mode"] in ("EXTERNAL", "POSITION") and s["abort_kind"] == "link_lost"
        assert s["phases"][-1]["name"] == "aborted"
        assert (log_dir / "flight.tlog").stat().st_size > 0 and (log_dir / "signals.csv").is_file()

    def test_that_a_lossy_downlink_that_loses_heartbeats_in_a_row_is_not_a_lost_link(self, tmp_path: Path) -> None:
        # 40 % of frames lost: three 1 Hz HEARTBEATs in a row go missing within the flight (judged on the
        # HEARTBEAT alone, this run aborted at 3.0 s of silence), while telemetry still arrives at ~60 Hz
        m = _load(SHORT)
        m["sim"]["faults"] = {"downlink_loss": 0.4}
        rc, s, _, err = _fly(tmp_path, m, "--no-plots", name="lossy")
        assert s["abort_kind"] != "link_lost", s["aborted_reason"]
        assert rc == 0 and s["success"], err[-2000:]
        # the loss seen from sequence gaps: 40 % of the telemetry, none of the lockstep echoes (no fault
        # touches those; one a tick among ~5 telemetry frames)
        assert s["messages_lost"] > 10_000 and 0.25 < s["downlink_loss_fraction"] < 0.4

    @pytest.mark.parametrize("t_reset_s", [15.0, 30.0])  # approaching; in the hover before the descent
    def test_that_an_estimator_position_reset_is_absorbed_and_the_payload_still_lands_on_the_drop_off(
            self, tmp_path: Path, t_reset_s: float) -> None:
        # EKF2 resets its position (a GPS glitch recovered): the estimate jumps 0.4 m north, the vehicle does
        # not move. Judged on the jump, the GCS flew the world 0.4 m off and dropped the payload 0.35-0.41 m
        # from the drop-off centre; it now shifts its mission frame by the reset (ODOMETRY.reset_counter)
        m = _load(SHORT)
        m["sim"]["realism"] = {"preset": "px4", "estimator": {"resets": [{"t_s": t_reset_s, "jump_m": [0.0, 0.4, 0.0]}]}}
        rc, s, _, err = _fly(tmp_path, m, "--no-plots", name=f"reset{t_reset_s:g}")
        assert rc == 0 and s["success"], err[-2000:]
        assert s["estimator_resets"] == 1 and s["payload_final_error_m"] < 0.15 and s["collisions"] == 0

    def test_that_an_absent_payload_aborts_to_a_landing(self, tmp_path: Path) -> None:
        m = _load(SHORT)
        m["sim"]["payload"]["enabled"] = False
        rc, s, _, _ = _fly(tmp_path, m, "--no-plots", name="absent")
        assert rc == 1
        assert "payload not seen" in s["aborted_reason"]
        assert [p["name"] for p in s["phases"]][-2:] == ["abort_land", "aborted"]
        assert s["armed_at_end"] is False and not s["grasped"]

    def test_that_a_failing_grasp_is_retried_once_then_aborted(self, tmp_path: Path) -> None:
        m = _load(SHORT)
        m["grasp"] = {"nominal_force_n": 0.4}  # below the 0.5 N activation the membrane needs to hold anything
        rc, s, _, _ = _fly(tmp_path, m, "--no-plots", name="weak")
        assert rc == 1
        assert s["aborted_reason"].startswith("grasp failed") and "attempt 2" in s["aborted_reason"]
        names = [p["name"] for p in s["phases"]]
        assert names.count("contact") == 2 and names.count("lift") == 2
        assert names[-2:] == ["abort_land", "aborted"] and s["armed_at_end"] is False

    def test_that_ctrl_c_lands_and_still_writes_the_log(self, tmp_path: Path) -> None:
        import signal
        import time

        log_dir, summary = tmp_path / "sigint-log", tmp_path / "sigint.json"
        proc = subprocess.Popen([sys.executable, "-m", "gcs", "run", str(SHORT), "--log-dir", str(log_dir),
                                 "--summary", str(summary), "--no-plots"], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        signals = log_dir / "signals.csv"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (not signals.is_file() or signals.stat().st_size < 60_000):
            time.sleep(0.2)  # airborne after a few hundred rows
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        s = json.loads(summary.read_text())
        assert proc.returncode == 1, err[-2000:]
        assert s["aborted_reason"] == "operator abort (Ctrl-C)"
        assert [p["name"] for p in s["phases"]][-2:] == ["abort_land", "aborted"] and s["armed_at_end"] is False
        assert (log_dir / "flight.tlog").stat().st_size > 0

    def test_that_a_broken_mission_file_exits_2_before_flying(self, tmp_path: Path) -> None:
        broken = ROOT / "tests" / "data" / "missions" / "obstacle_over_payload.yaml"
        rc, s, log_dir, err = _fly(tmp_path, broken, "--no-plots", name="broken")
        assert rc == 2 and s == {} and not log_dir.exists()
        assert "$.payload.position_m: lies inside obstacle car" in err
