"""Flight log: the signal table round-trips, the summary follows DESIGN.md's contract, plots draw."""

from __future__ import annotations

import argparse
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from gcs.flightlog import (
    COLUMNS,
    SUMMARY_KEYS,
    RunStats,
    SignalWriter,
    make_summary,
    read_signals,
    write_summary,
)
from gcs.flightlog.plots import PLOT_FILES
from gcs.flightlog.plots import main as plot_main

ROOT = Path(__file__).resolve().parents[1]


def _fake_flight(log_dir: Path) -> None:
    """A short synthetic flight: climb, fly east, touch down with force, lift."""
    with SignalWriter(log_dir / "signals.csv") as w:
        for i in range(300):
            t = i * 0.1
            phase = "approach" if t < 15 else ("contact" if t < 22 else "lift")
            f = 0.0 if phase == "approach" else 2.0 + 0.1 * math.sin(t)
            w.write({"t_s": t, "phase": phase, "zeta": 1.0 if phase == "contact" else 0.0, "c_lock": 1.0,
                     "x_m": t, "y_m": 0.1 * t, "z_m": 1.0, "yaw_rad": 0.0, "vx_m_s": 1.0, "vy_m_s": 0.1,
                     "vz_m_s": 0.0, "yaw_rate_rad_s": 0.0, "cmd_vx_m_s": 1.0, "f_m_n": f, "f_ref_n": 2.0,
                     "beta": 1.0 if t < 18 else 0.0, "gripper_state": "OPEN", "payload_x_m": 15.0,
                     "payload_y_m": 1.5, "mpc_cost": float("nan"), "mpc_status": "converged"})


class TestMissionSignalTable:
    def test_that_rows_round_trip_with_nan_for_missing(self, tmp_path: Path) -> None:
        _fake_flight(tmp_path)
        sig = read_signals(tmp_path / "signals.csv")
        assert set(sig) == set(COLUMNS)
        assert sig["t_s"].size == 300
        assert sig["x_m"][10] == pytest.approx(1.0)
        assert np.isnan(sig["mpc_cost"]).all() and np.isnan(sig["u_t_n"]).all()
        assert sig["phase"][0] == "approach" and sig["mpc_status"][0] == "converged"

    def test_that_an_unknown_column_is_refused(self, tmp_path: Path) -> None:
        with SignalWriter(tmp_path / "s.csv") as w, pytest.raises(KeyError, match="fm_n"):
            w.write({"t_s": 0.0, "fm_n": 1.0})

    def test_that_rows_are_on_disk_before_close(self, tmp_path: Path) -> None:
        w = SignalWriter(tmp_path / "s.csv", flush_every=10)
        for i in range(25):
            w.write({"t_s": float(i)})
        assert read_signals(tmp_path / "s.csv")["t_s"].size == 20  # an interrupted run keeps what was flushed
        w.close()
        assert read_signals(tmp_path / "s.csv")["t_s"].size == 25


class TestMissionSummary:
    def test_that_the_summary_has_the_contract_keys_in_order(self, tmp_path: Path) -> None:
        stats = RunStats(grasped=True, released_xy_m=(14.4, -3.1), payload_final_xy_m=(14.6, -2.9),
                         dropoff_xy_m=(14.5, -3.0), contact_forces_n=[1.9, 2.0, 2.1, 2.2], mpc_solve_s=[1e-3, 2e-3],
                         min_clearance_m=0.4, mission_time_s=80.0)
        s = make_summary(stats, phases=[{"name": "done", "t_start_s": 0.0, "t_end_s": 1.0}], finished=True,
                         aborted_reason=None, log_dir=tmp_path)
        assert tuple(s) == SUMMARY_KEYS
        assert s["success"] and s["delivered"]
        assert s["payload_final_error_m"] == pytest.approx(math.hypot(0.1, 0.1), abs=1e-4)
        assert s["contact_force_mean_n"] == pytest.approx(2.05)
        assert s["contact_force_max_n"] == pytest.approx(2.2)
        assert s["contact_force_rms_error_n"] == pytest.approx(math.sqrt((0.01 + 0 + 0.01 + 0.04) / 4), abs=1e-4)
        assert s["mpc_solve_ms"]["max"] == pytest.approx(2.0)
        write_summary(tmp_path / "summary.json", s)
        assert json.loads((tmp_path / "summary.json").read_text()) == s

    def test_that_an_aborted_run_is_not_a_success_and_unknowns_are_null(self, tmp_path: Path) -> None:
        s = make_summary(RunStats(), phases=[], finished=False, aborted_reason="link lost", log_dir=None)
        assert not s["success"] and not s["delivered"] and s["aborted_reason"] == "link lost"
        assert s["contact_force_mean_n"] is None and s["min_obstacle_clearance_m"] is None
        assert s["collisions"] is None and s["abort_kind"] == "internal_error"
        write_summary(tmp_path / "s.json", s)  # no NaN/inf reaches the JSON
        json.loads((tmp_path / "s.json").read_text())

    def test_that_a_payload_outside_the_area_is_not_delivered(self) -> None:
        stats = RunStats(grasped=True, released_xy_m=(0.0, 0.0), payload_final_xy_m=(0.9, 0.0), dropoff_radius_m=0.5)
        s = make_summary(stats, phases=[], finished=True, aborted_reason=None, log_dir=None)
        assert not s["delivered"] and not s["success"]


class TestMissionPlots:
    def test_that_plot_redraws_the_four_figures(self, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
        _fake_flight(tmp_path)
        shutil.copy(ROOT / "missions" / "parking_garage.yaml", tmp_path / "mission.yaml")
        assert plot_main(argparse.Namespace(log_dir=tmp_path)) == 0
        for name in PLOT_FILES:
            assert (tmp_path / name).stat().st_size > 10_000
        assert "path.png" in capsys.readouterr().out

    def test_that_plot_of_a_non_log_dir_exits_2(self, tmp_path: Path) -> None:
        assert plot_main(argparse.Namespace(log_dir=tmp_path)) == 2
