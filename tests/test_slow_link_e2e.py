"""Issue 25 acceptance, clocks over slow links: the real `aerograsp run` on the bundled simulator with the
simulator's link faults (vehicle-time latency and loss both ways; lockstep, real UDP on 127.0.0.1). Slow.

A 120 ms / 10 % radio: TIMESYNC knows the camera clock to about +-125 ms, inside the 150 ms limit, so
preflight passes and the frames are used (before issue 25: "camera stream delivered no frame" with 83
frames received). A 250 ms link is refused at preflight with the round trip and the bound."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"

pytestmark = pytest.mark.slow


def _fly(tmp: Path, name: str, latency_s: float, loss: float) -> tuple[int, dict[str, Any], str]:
    m = yaml.safe_load(SHORT.read_text())
    m["sim"]["faults"] = {"uplink_latency_s": latency_s, "downlink_latency_s": latency_s,
                          "uplink_loss": loss, "downlink_loss": loss}
    m.setdefault("timeouts", {})["approach_s"] = 60.0  # the verdicts are early: no need to wait for more
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(m, sort_keys=False))
    log_dir = tmp / f"{name}-log"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(log_dir), "--no-plots",
                           "--seed", "3"], capture_output=True, text=True, timeout=900, cwd=ROOT, check=False)
    summary = log_dir / "summary.json"
    return proc.returncode, json.loads(summary.read_text()) if summary.is_file() else {}, proc.stderr


def test_that_a_120_ms_lossy_link_passes_preflight_and_uses_the_frames(tmp_path: Path) -> None:
    _, s, err = _fly(tmp_path, "radio", 0.12, 0.10)
    assert s, err[-2000:]
    phases = [p["name"] for p in s["phases"]]
    assert "takeoff" in phases, s["aborted_reason"]
    sync = s["timesync"]
    assert 0.12 <= sync["error_bound_s"] < 0.15 and sync["rejected"] == 0
    assert s["first_detection_t_s"] is not None  # frames on vehicle time reached perception


def test_that_a_250_ms_link_is_refused_with_the_true_reason(tmp_path: Path) -> None:
    rc, s, err = _fly(tmp_path, "slow", 0.25, 0.0)
    assert rc != 0 and s, err[-2000:]
    reason = s["aborted_reason"]
    assert "no frame" not in reason
    assert "TIMESYNC round trip" in reason and "the camera clock is known to +-" in reason
    assert "limit 150 ms" in reason and "run the GCS on the companion computer" in reason
    assert [p["name"] for p in s["phases"]][-1] in ("aborted", "preflight_failed", "preflight")
