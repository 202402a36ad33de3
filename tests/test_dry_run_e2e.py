"""Issue 22 item 5's done-when: the dry run (`aerograsp run --no-grasp`) flies the garage to the end
against the stock personality (no gripper component, no dialect), exit 0.

On the bundled simulator in process (`sim.gripper_served_by: none`, lockstep) and, in real time, over
`--connect` against `aerograsp sim --stock` in its own process (tests/data/missions/realtime_short.yaml,
which sets the data-link-loss failsafe as an operator would). `aerograsp sim` serves its camera stream on
its default TCP port 5601 (tests/conftest.py groups this module with the other fixed-port tests).
Slow: some 20 s and about a minute of wall time.
"""

from __future__ import annotations

import collections
import contextlib
import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from test_mission_e2e import GARAGE, _fly
from test_realtime_connect import _free_udp_port, _mission

from mavlink_dialect.codec import MavCodec, dialect

ROOT = Path(__file__).resolve().parents[1]
ROUTE = ["preflight", "takeoff", "approach", "transit", "return", "land", "done"]
GCS_SYSID = 245

pytestmark = pytest.mark.slow


def _gripper_commands(tlog: Path) -> list[str]:
    """Every gripper command the GCS sent (UG_GRIPPER_COMMAND, MAV_CMD_DO_GRIPPER) in a flight's tlog."""
    out = []
    for m in MavCodec(255, 190).feed(tlog.read_bytes()):
        if m.get_srcSystem() != GCS_SYSID:
            continue
        if m.get_type() == "UG_GRIPPER_COMMAND" or (
                m.get_type() in ("COMMAND_LONG", "COMMAND_INT") and getattr(m, "command", None) == dialect.MAV_CMD_DO_GRIPPER):
            out.append(m.get_type())
    return out


def _check_dry(rc: int, s: dict[str, Any], err: str) -> None:
    assert rc == 0, err[-3000:]
    assert s["dry_run"] is True and s["success"] is True and s["aborted_reason"] is None
    assert s["grasped"] is False and s["delivered"] is False
    assert [p["name"] for p in s["phases"]] == ROUTE
    assert s["payload_final_error_m"] is None and s["contact_force_mean_n"] is None
    assert s["payload_mass_estimate_kg"] is None


def test_the_dry_run_flies_the_garage_to_the_end_on_the_stock_personality(tmp_path: Path) -> None:
    m = yaml.safe_load(GARAGE.read_text())
    m["sim"]["gripper_served_by"] = "none"  # a stock PX4: no gripper component, no dialect
    rc, s, log_dir, err = _fly(tmp_path, m, "--no-grasp", "--lockstep", "--no-plots", name="dry")
    _check_dry(rc, s, err)
    assert s["collisions"] == 0 and s["min_obstacle_clearance_m"] > 0.1
    assert s["mission_time_s"] < 240.0
    # the look hover beside the payload estimate: the camera saw the (simulated) payload
    assert s["first_detection_t_s"] is not None and s["payload_estimate_error_m"] < 0.1
    pre = json.loads((log_dir / "preflight.json").read_text())
    assert pre["problems"] == [] and any(line.startswith("dry run: no gripper required") for line in pre["lines"])
    assert _gripper_commands(log_dir / "flight.tlog") == []
    counts = collections.Counter(m.get_type() for m in MavCodec(255, 190).feed((log_dir / "flight.tlog").read_bytes()))
    assert counts["UG_GRIPPER_STATUS"] == 0  # nothing served a gripper


@contextlib.contextmanager
def _stock_sim(mission: Path, gcs_port: int) -> Iterator[subprocess.Popen[str]]:
    """`aerograsp sim --stock` in real time, listening for the GCS."""
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "sim", str(mission), "--stock", "--listen",
                             f"udpin:127.0.0.1:{gcs_port}"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "MAVLink system" in line:
                assert "stock: no gripper" in line, line
                break
            if not line:
                break
        assert proc.poll() is None, "the simulator did not start"
        threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
        yield proc
    finally:
        proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=20)
        if proc.poll() is None:
            proc.kill()


def test_the_dry_run_flies_over_connect_against_aerograsp_sim_stock(tmp_path: Path) -> None:
    gcs_port = _free_udp_port()
    mission = _mission(tmp_path, name="dry_rt")
    log_dir, summary = tmp_path / "dry-rt-log", tmp_path / "dry-rt.json"
    with _stock_sim(mission, gcs_port):
        r = subprocess.run([sys.executable, "-m", "gcs", "run", str(mission), "--connect",
                            f"udpout:127.0.0.1:{gcs_port}", "--no-grasp", "--log-dir", str(log_dir), "--summary",
                            str(summary), "--no-plots"], cwd=ROOT, capture_output=True, text=True, timeout=400,
                           check=False)
    s = json.loads(summary.read_text()) if summary.is_file() else {}
    _check_dry(r.returncode, s, r.stderr)
    assert s["metrics_source"] == "vehicle_estimate" and s["collisions"] is None
    assert _gripper_commands(log_dir / "flight.tlog") == []
