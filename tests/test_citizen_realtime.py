"""Issue 23's real-time checks: `aerograsp run --connect` against `aerograsp sim` in its own process.

Who took the vehicle is reported from evidence: a link gap longer than COM_OF_LOSS_T is PX4's
offboard-loss failsafe (with the gap), a mode set by a second MAVLink client (as QGroundControl would) is
another ground station, a scripted RC takeover is the pilot. Slow: minutes of wall time.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import pytest
from test_realtime_connect import _finish, _free_udp_port, _mission, _Pilot, _run, _sim

from aerocommon.px4 import Px4Mode

pytestmark = pytest.mark.slow


def _events(log_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (log_dir / "events.jsonl").read_text().splitlines()]


def test_that_a_link_gap_is_reported_as_the_offboard_loss_failsafe_with_its_gap(tmp_path: Path) -> None:
    gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
    # 1.6 s of silence both ways mid-flight: longer than COM_OF_LOSS_T (1 s), shorter than the GCS's link_lost_s (3 s)
    mission = _mission(tmp_path, {"link_drop_start_s": 14.0, "link_drop_duration_s": 1.6}, name="gap")
    with _sim(mission, gcs_port, pilot_port):
        proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="gap")
        rc, s, err = _finish(proc, summary)
    assert rc == 1, err[-3000:]
    assert s["abort_kind"] == "autopilot_failsafe", s["aborted_reason"]
    reason = s["aborted_reason"]
    assert "offboard-loss failsafe" in reason and "COM_OF_LOSS_T 1 s" in reason
    gap = float(re.search(r"for (\d+\.\d) s > COM_OF_LOSS_T", reason).group(1))  # type: ignore[union-attr]
    print(f"reported: {reason}")
    assert 1.0 < gap < 3.0
    modes = [e for e in _events(log_dir) if e["kind"] == "mode" and e.get("cause") == "offboard_loss"]
    assert modes and modes[0]["by"] == "autopilot_failsafe"


def test_that_a_mode_set_by_a_second_ground_station_is_reported_as_such(tmp_path: Path) -> None:
    gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
    mission = _mission(tmp_path, name="qgc")
    with _sim(mission, gcs_port, pilot_port):
        qgc = _Pilot(pilot_port)  # system 42, component 191, as a second ground station on its own link
        proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="qgc")
        assert qgc.wait_mode(Px4Mode.OFFBOARD, armed=True, timeout_s=120), "the GCS never took control"
        time.sleep(3.0)
        qgc.set_mode(Px4Mode.AUTO_LOITER)  # QGroundControl's Hold button
        rc, s, err = _finish(proc, summary)
    assert rc == 1, err[-3000:]
    assert s["abort_kind"] == "ground_station_takeover", s["aborted_reason"]
    assert "system 42 component 191" in s["aborted_reason"]
    print(f"reported: {s['aborted_reason']}")
    assert any(e["kind"] == "foreign" for e in _events(log_dir))


def test_that_a_scripted_rc_takeover_is_reported_as_the_pilot(tmp_path: Path) -> None:
    gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
    mission = _mission(tmp_path, name="rc")
    data = json.loads(json.dumps(__import__("yaml").safe_load(mission.read_text())))
    data["sim"]["realism"]["pilot"]["script"] = [{"on_event": "offboard", "after_s": 4.0, "action": "posctl"}]
    mission.write_text(__import__("yaml").safe_dump(data, sort_keys=False))
    with _sim(mission, gcs_port, pilot_port):
        proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="rc")
        rc, s, err = _finish(proc, summary)
    assert rc == 1, err[-3000:]
    assert s["abort_kind"] == "pilot_takeover", s["aborted_reason"]
    assert "RC channel" in s["aborted_reason"] or "Pilot took over" in s["aborted_reason"]
    print(f"reported: {s['aborted_reason']}")
