"""`aerograsp scenario force`: summary JSON contract and the Fig. 6-like plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs import cli
from scenarios.cli import options_from_args
from scenarios.options import ScenarioOptions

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


class TestScenarioOptions:
    def test_that_the_command_line_becomes_typed_options_once(self) -> None:
        args = cli.build_parser().parse_args(["scenario", "2", "--summary", "s.json", "--solver", "ipopt"])
        assert options_from_args(args) == ScenarioOptions(which="2", summary=Path("s.json"), solver="ipopt")
        bare = options_from_args(cli.build_parser().parse_args(["scenario", "force"]))
        assert (bare.summary, bare.plot, bare.solver, bare.seed) == (None, None, "panoc", 0)

    def test_that_options_refuse_what_no_scenario_is(self) -> None:
        with pytest.raises(ValueError, match="must be one of 1, 2, 3, force"):
            ScenarioOptions(which="4")
        with pytest.raises(ValueError, match="--solver: must be one of panoc, ipopt"):
            ScenarioOptions(which="1", solver="fatrop")  # type: ignore[arg-type]
