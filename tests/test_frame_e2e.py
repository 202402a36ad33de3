"""Issue 13 item 3 end to end: a geodetic mission frame on a vehicle that boots 30 m from the world origin.

The bundled simulator (lockstep, boot-relative LOCAL_POSITION_NED, GPS_GLOBAL_ORIGIN at its boot point)
is flown with `frame.origin` set to the simulator's geodetic origin: preflight places the autopilot's
origin in the mission frame and the mission succeeds; with `home` 3 m off, preflight refuses. Slow.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "tests" / "data" / "missions" / "realtime_short.yaml"
SIM_ORIGIN = {"lat_deg": 49.6266, "lon_deg": 6.1590, "alt_m": 300.0}  # hil_sim's default geodetic origin

pytestmark = pytest.mark.slow


def _fly(tmp: Path, data: dict[str, Any], name: str) -> tuple[int, dict[str, Any], dict[str, Any], str]:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    log_dir, summary = tmp / f"{name}-log", tmp / f"{name}.json"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(log_dir), "--summary",
                           str(summary), "--no-plots"], capture_output=True, text=True, timeout=900, cwd=ROOT, check=False)
    pre = json.loads((log_dir / "preflight.json").read_text()) if (log_dir / "preflight.json").is_file() else {}
    return proc.returncode, json.loads(summary.read_text()), pre, proc.stderr


def test_that_a_vehicle_off_home_is_refused_with_a_geodetic_origin(tmp_path: Path) -> None:
    data = yaml.safe_load(MISSION.read_text())
    # the mission's origin 3 m west of the simulator's: the vehicle then stands 3 m east of home
    west = math.degrees(3.0 / (6_371_000.0 * math.cos(math.radians(SIM_ORIGIN["lat_deg"]))))
    data["frame"] = {"origin": {**SIM_ORIGIN, "lon_deg": SIM_ORIGIN["lon_deg"] - west}}
    rc, s, pre, err = _fly(tmp_path, data, "off")
    assert rc == 1, err[-2000:]
    assert s["abort_kind"] == "preflight", s["aborted_reason"]
    found = re.search(r"vehicle is ([0-9.]+) m from home", s["aborted_reason"])
    assert found is not None and float(found.group(1)) == pytest.approx(3.0, abs=0.1)  # the simulator's sphere: 6378 km
    assert s["armed_at_end"] is False and pre["frame_offset_enu_m"] is None


def test_that_a_geodetic_origin_anchors_the_mission_and_it_succeeds(tmp_path: Path) -> None:
    data = yaml.safe_load(MISSION.read_text())
    data["frame"] = {"origin": SIM_ORIGIN}
    rc, s, pre, err = _fly(tmp_path, data, "geo")
    assert rc == 0, err[-2000:]
    assert s["success"] and pre["problems"] == []
    off = pre["frame_offset_enu_m"]
    # the boot point (the body at rest, 0.07 m up), from GPS_GLOBAL_ORIGIN; x within the sim's 6378 km sphere
    assert off == pytest.approx([30.0, -20.0, 0.07], abs=0.05)
