"""`aerograsp scenario force`: summary JSON contract and the Fig. 6-like plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs import cli

KEYS = ("settle_time_s", "close_time_s", "force_rms_error_n", "force_max_n", "force_min_during_jam_n",
        "chatter_index")


class TestForceScenarioCli:
    @pytest.mark.slow
    def test_that_scenario_force_writes_summary_and_plot(self, tmp_path: Path) -> None:
        summary, plot = tmp_path / "force.json", tmp_path / "force.png"
        rc = cli.main(["scenario", "force", "--summary", str(summary), "--plot", str(plot)])
        assert rc == 0
        data = json.loads(summary.read_text())
        assert data["scenario"] == "force"
        for key in KEYS:
            assert key in data and key in data["sign"], key
        assert data["jam_duration_s"] >= 15.0
        assert data["settle_time_s"] < data["close_time_s"]
        assert data["chatter_ratio_sign_over_sat"] > 20.0
        # with sign(s) the steady-state close condition is never met (bang-bang chatter)
        assert data["sign"]["chatter_index"] > data["chatter_index"]
        assert set(data["other_contact_models"]) == {"eq1", "blend"}
        assert plot.stat().st_size > 10_000 and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
