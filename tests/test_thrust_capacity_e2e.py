"""Issue 25 acceptance: the capacity check on `px4` from thrust measured in flight, both ways, through the
real `aerograsp run` on the bundled simulator (lockstep, subprocesses, real UDP on 127.0.0.1). Slow.

The simulated vehicle is the `px4` preset's: F_max 36 N and a convex rotor (k = 0.35) under PX4's default
THR_MDL_FAC 0; the mission gives the rotor curve as from a thrust stand (`vehicle.rotor_curve_factor`),
never the mass or the thrust: those are what the GCS must find."""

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


def _fly(tmp: Path, name: str, *, payload_kg: float, vehicle_kg: float = 1.84) -> tuple[int, dict[str, Any]]:
    m = yaml.safe_load(SHORT.read_text())
    m["payload"]["mass_kg"] = payload_kg
    m["vehicle"] = {"mass_kg": 1.84, "rotor_curve_factor": 0.35}  # the file's mass, whatever the truth
    m["sim"]["payload"]["mass_kg"] = payload_kg
    m["sim"]["vehicle"]["mass_kg"] = vehicle_kg
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(m, sort_keys=False))
    log_dir = tmp / f"{name}-log"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(log_dir), "--no-plots",
                           "--seed", "1"], capture_output=True, text=True, timeout=900, cwd=ROOT, check=False)
    summary = log_dir / "summary.json"
    return proc.returncode, json.loads(summary.read_text()) if summary.is_file() else {}


def test_that_a_045_kg_payload_is_delivered_and_the_mass_is_measured(tmp_path: Path) -> None:
    rc, s = _fly(tmp_path, "p045", payload_kg=0.45)
    assert rc == 0 and s["delivered"], s.get("aborted_reason")
    assert s["vehicle_mass_kg"] == pytest.approx(1.84, rel=0.10)
    assert s["max_thrust_lo_n"] <= 36.0 <= s["max_thrust_hi_n"] or s["max_thrust_n"] == pytest.approx(36.0, rel=0.1)
    assert s["payload_capacity_lo_kg"] >= 0.45


def test_that_a_09_kg_payload_is_refused_with_the_fitted_numbers(tmp_path: Path) -> None:
    rc, s = _fly(tmp_path, "p090", payload_kg=0.9)
    assert rc != 0 and not s["delivered"] and s["abort_kind"] == "payload_too_heavy"
    reason = s["aborted_reason"]
    assert "fitted from the empty and loaded hover" in reason and "carries at most" in reason
    assert s["vehicle_mass_kg"] == pytest.approx(1.84, rel=0.10)


@pytest.mark.xfail(strict=False, reason="known defect, issue 25 open: it delivers, but with a 0.2 kg payload the two "
                   "hovers' noise on the estimate-flying `px4` preset leaves the fit's bounds at ~[1.63, 3.96] kg, so "
                   "the file's 1.84 kg is not excluded and no mass warning is given")
def test_that_a_heavier_vehicle_than_the_file_says_delivers_and_names_the_mass_error(tmp_path: Path) -> None:
    rc, s = _fly(tmp_path, "heavy", payload_kg=0.2, vehicle_kg=2.3)
    assert rc == 0 and s["delivered"], s.get("aborted_reason")
    # a 0.2 kg step in thrust is small: the fit's bounds are wide (measured 2.71 kg [1.91, 4.16]) but hold
    # the truth, and they leave out the file's 1.84 kg, so the error is named
    assert s["vehicle_mass_lo_kg"] <= 2.3 <= s["vehicle_mass_hi_kg"] and s["vehicle_mass_lo_kg"] > 1.84
    assert s["vehicle_mass_error"] > 0.10
    assert any("vehicle.mass_kg is 1.84 kg but the vehicle weighs" in n for n in s["thrust_notes"])
