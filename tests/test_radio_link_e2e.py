"""Issue 24 done-when: a mission flown over a 57600-baud `radio` link delivers or aborts naming the link.

The garage over `sim.realism.link: {kind: radio}` (lockstep, the real CLI): the GCS's 100 Hz setpoints
(~6.5 kB/s) do not fit the SiK radio's 5.76 kB/s, the radio's RADIO_STATUS shows its rxerrors growing,
and the GCS ends the flight during take-off (`gcs.link.radio`): `link_lost`, exit 3, the reason naming
the radio and its numbers, long before any phase's time-out. Preflight printed the radio first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from test_mission_e2e import GARAGE, _fly

pytestmark = pytest.mark.slow


@pytest.fixture(name="radio_run", scope="module")
def fixture_radio_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path, str]:
    mission = yaml.safe_load(GARAGE.read_text())
    mission["sim"].setdefault("realism", {})["link"] = {"kind": "radio"}
    return _fly(tmp_path_factory.mktemp("radio"), mission, "--no-plots", name="garage_radio")


def test_that_the_garage_over_a_57600_baud_radio_delivers_or_aborts_naming_the_link(radio_run: tuple) -> None:
    rc, s, log_dir, err = radio_run
    if rc == 0:  # a GCS that fits the radio may deliver
        assert s["success"] and s["delivered"], err[-2000:]
        return
    assert rc == 3, err[-2000:]  # link_lost: exit 3
    assert s["abort_kind"] == "link_lost"
    reason = s["aborted_reason"]
    assert reason.startswith("radio link saturated: RADIO_STATUS from system 51 component 68"), reason
    assert "rxerrors +" in reason and "kB/s" in reason and "57600-baud" in reason
    assert s["mission_time_s"] < 120.0  # noticed in take-off, not at the descend time-out (180 s)
    assert "takeoff" in [p["name"] for p in s["phases"]] and s["phases"][-2]["name"] == "abort_land"
    assert s["collisions"] == 0 and s["armed_at_end"] is False  # landed by the GCS's LAND, disarmed
    assert "preflight: telemetry radio (system 51 component 68): RSSI 200" in err
    assert (log_dir / "events.jsonl").read_text().count('"command": "MAV_CMD_NAV_LAND"') >= 1
