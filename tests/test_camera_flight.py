"""Issue 14 acceptance: camera choice, one clock and record/replay through the real `aerograsp run` on
the bundled simulator (lockstep, subprocesses, real UDP/TCP on 127.0.0.1). Slow by nature."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs.perception import realsense_available

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
OFFSET_S, DRIFT_PPM = 1234.5, 400.0

pytestmark = pytest.mark.slow
Flown = tuple[int, dict[str, Any], Path, str]  # exit code, summary, log dir, stderr


def _mission(tmp: Path, name: str, **changes: Any) -> Path:
    m = yaml.safe_load(SHORT.read_text())
    for dotted, value in changes.items():
        *head, last = dotted.split("__")
        node = m
        for key in head:
            node = node.setdefault(key, {})
        node[last] = value
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(m, sort_keys=False))
    return path


def _aerograsp(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=900,
                          cwd=ROOT, check=False)


def _fly(tmp: Path, mission: Path, *extra: str, name: str = "run") -> tuple[int, dict[str, Any], Path, str]:
    log_dir = tmp / f"{name}-log"
    proc = _aerograsp("run", str(mission), "--log-dir", str(log_dir), "--no-plots", *extra)
    summary = log_dir / "summary.json"
    return proc.returncode, json.loads(summary.read_text()) if summary.is_file() else {}, log_dir, proc.stderr


@pytest.fixture(name="clock_flight", scope="module")
def fixture_clock_flight(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path, str]:
    tmp = tmp_path_factory.mktemp("clock")
    # the clock is under test: an estimator without EKF2's bias (on `px4` its ~3 cm drift between the
    # camera's fix and the truth would be most of the 2 cm budget, whatever the clock does)
    mission = _mission(tmp, "clock", sim__companion_clock={"offset_s": OFFSET_S, "drift_ppm": DRIFT_PPM},
                       sim__realism={"preset": "ideal"})
    return _fly(tmp, mission, "--record-camera", "--seed", "2", name="clock")


class TestOneClock:
    def test_that_the_payload_estimate_stays_within_2_cm_with_a_clock_offset_and_drift(self, clock_flight: Flown) -> None:
        rc, s, log_dir, err = clock_flight
        assert rc == 0, err[-2000:]
        sync = s["timesync"]
        assert sync["offset_s"] == pytest.approx(-OFFSET_S, abs=sync["error_bound_s"] + 0.001)
        assert sync["error_bound_s"] < 0.03
        assert s["camera_source"] == "sim" and s["payload_estimate_error_m"] < 0.02
        truth = yaml.safe_load(SHORT.read_text())["sim"]["payload"]
        centre = (truth["position_m"][0], truth["position_m"][1], truth["position_m"][2] + 0.5 * truth["height_m"])
        with (log_dir / "detections.csv").open() as fh:
            rows = [r for r in csv.DictReader(fh) if r["confirmed"] == "1"]
        assert rows, "perception never confirmed the payload"
        errors = sorted(math.dist(centre, [float(r[k]) for k in ("est_x_m", "est_y_m", "est_z_m")]) for r in rows)
        # the confirmed world estimates over the flight, not only the one at contact: 95 % within 2 cm;
        # the first close fixes of the look hover move it by up to ~3 cm for a few frames (also without
        # a clock offset), hence the 4 cm bound on the worst
        assert errors[int(0.95 * (len(errors) - 1))] < 0.02 and errors[-1] < 0.04


class TestRecordReplay:
    def test_that_a_recorded_flight_replays_to_its_logged_detections(self, clock_flight: Flown) -> None:
        rc, s, log_dir, err = clock_flight
        assert rc == 0, err[-2000:]
        frames = list((log_dir / "camera" / "rgb").glob("*.png"))
        assert len(frames) == s["camera_frames_recorded"] > 10
        proc = _aerograsp("replay", str(log_dir))
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        last = proc.stdout.strip().splitlines()[-1]
        n = sum(1 for _ in (log_dir / "detections.csv").open()) - 1
        assert last == f"{n} of {n} detection rows identical to the flight's log"
        assert "DIFFERENT" not in proc.stdout and " ok " in proc.stdout  # accepted detections were replayed

    def test_that_replay_names_a_log_without_a_recording(self, tmp_path: Path) -> None:
        proc = _aerograsp("replay", str(tmp_path))
        assert proc.returncode == 2 and str(tmp_path) in proc.stderr


class TestCameraChoice:
    def test_that_a_required_camera_refuses_none_in_preflight(self, tmp_path: Path) -> None:
        rc, s, _, err = _fly(tmp_path, _mission(tmp_path, "req", camera__required=True), "--camera", "none")
        assert rc == 1 and s["camera_source"] == "none"
        assert s["aborted_reason"] == "preflight failed: camera.required is true but the camera is 'none'"
        assert [p["name"] for p in s["phases"]][-1] != "takeoff" and not s["grasped"]

    def test_that_realsense_without_the_package_or_a_device_fails_preflight_naming_why(self, tmp_path: Path) -> None:
        rc, s, _, err = _fly(tmp_path, SHORT, "--camera", "realsense")
        assert rc == 1 and s["camera_source"] == "none (realsense failed)"
        if realsense_available():  # the package (the `realsense` extra) but no camera on this machine
            assert "no RealSense device connected" in s["aborted_reason"]
        else:
            assert "pyrealsense2" in s["aborted_reason"] and "aerograsp[realsense]" in err

    def test_that_a_bad_camera_text_is_bad_input(self, tmp_path: Path) -> None:
        proc = _aerograsp("run", str(SHORT), "--camera", "webcam")
        assert proc.returncode == 2 and "realsense[:SERIAL]" in proc.stderr

    def test_that_camera_none_flies_on_the_prior_and_says_so(self, tmp_path: Path) -> None:
        rc, s, log_dir, err = _fly(tmp_path, _mission(tmp_path, "none", camera__source="none"), name="none")
        assert s["camera_source"] == "none" and s["first_detection_t_s"] is None, err[-2000:]
        assert "approach" in [p["name"] for p in s["phases"]]  # past preflight, on the prior alone
        assert not (log_dir / "detections.csv").exists()
