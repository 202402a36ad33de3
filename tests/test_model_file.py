"""Issue 25 item 4: eq. (7) with and without a dead time, Table 1's distance from the vehicle, and
`aerograsp run --model FILE` flying the identified model."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gcs.mission.errors import MissionFileError
from gcs.mission.model_file import apply_model_file
from gcs.mission.schema import load_mission
from gcs.sysid.command import format_table, to_yaml_snippet
from gcs.sysid.fit import fit_step_response

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"


def _fopdt(tau_s: float, dead_s: float, k: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A px4-like axis: 0.5 m/s step at t = 1 s, lag tau after a dead time, a little noise."""
    t = np.arange(0.0, 6.0, 0.01)
    u = np.where(t >= 1.0, 0.5, 0.0)
    dt = t - 1.0 - dead_s
    y = np.where(dt > 0, k * 0.5 * (1.0 - np.exp(-dt / tau_s)), 0.0)
    return t, u, y + np.random.default_rng(0).normal(0.0, 0.003, t.size)


def test_that_the_dead_time_is_found_and_both_fits_and_table_1_are_reported() -> None:
    fit = fit_step_response(*_fopdt(0.40, 0.26), axis="x")
    assert fit.tau_s == pytest.approx(0.40, abs=0.04) and fit.dead_time_s == pytest.approx(0.26, abs=0.04)
    assert fit.tau_no_dead_s == pytest.approx(0.66, abs=0.05)  # (7) alone puts the delay into the lag
    assert fit.rms_residual < fit.rms_no_dead < fit.rms_table1  # Table 1 (0.51 s, no delay) is furthest
    text = format_table([fit])
    assert "(7) no dead time" in text and "Table 1 vs this vehicle: worst axis x: tau 0.51 s vs 0.40 s + 0.2" in text


def test_that_run_model_replaces_only_the_mpc_model(tmp_path: Path) -> None:
    fits = [fit_step_response(*_fopdt(0.40, 0.26), axis="x"), fit_step_response(*_fopdt(0.3, 0.1), axis="z")]
    path = tmp_path / "model.yaml"
    path.write_text(to_yaml_snippet(fits))
    m0 = load_mission(SHORT)
    m = apply_model_file(m0, path)
    assert m.mpc.model.tau_s[0] == pytest.approx(0.40, abs=0.04) and m.mpc.model.tau_s[1] == 0.51  # y: Table 1
    assert m.mpc.model.tau_s[2] == pytest.approx(0.3, abs=0.04)
    assert m.model_copy(update={"mpc": m0.mpc}) == m0  # nothing else changed


def test_that_a_bad_model_file_names_file_field_and_value(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("mpc:\n  model:\n    tau_s: [0.5, 0.5, -0.4, 0.5]\n")
    with pytest.raises(MissionFileError, match="tau_s"):
        apply_model_file(load_mission(SHORT), bad)
    other = tmp_path / "other.yaml"
    other.write_text("flight: {cruise_speed_m_s: 3}\nmpc: {model: {}}\n")
    with pytest.raises(MissionFileError, match=r"\$\.flight"):
        apply_model_file(load_mission(SHORT), other)
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(SHORT), "--model", str(bad)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, check=False)
    assert proc.returncode == 2 and "--model" in proc.stderr and "bad.yaml" in proc.stderr
