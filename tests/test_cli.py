"""The `aerograsp` command line: contract of DESIGN.md (subcommands, version, exit codes)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from aerocommon.constants import ExitCode
from gcs import cli
from gcs.flight.options import RunOptions

SHORT = Path(__file__).resolve().parent / "data" / "missions" / "e2e_short.yaml"


class TestCli:
    def test_that_version_prints_the_package_version(self, capsys: pytest.CaptureFixture[str]) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["--version"])
        assert exc.value.code == 0
        assert capsys.readouterr().out.startswith("aerograsp ")

    @pytest.mark.parametrize("command", ["run", "sim", "validate", "scenario", "identify", "plot"])
    def test_that_every_design_subcommand_is_registered(self, command: str) -> None:
        assert command in cli.HANDLERS
        with pytest.raises(SystemExit) as exc:  # argparse: 0 for a known subcommand's help, 2 otherwise
            cli.build_parser().parse_args([command, "--help"])
        assert exc.value.code == 0

    def test_that_usage_errors_exit_2(self) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["scenario", "7"])
        assert exc.value.code == 2

    def test_that_speed_and_lockstep_are_exclusive(self) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["run", "m.yaml", "--speed", "2", "--lockstep"])
        assert exc.value.code == 2

    def test_that_a_non_positive_speed_is_a_usage_error(self) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["sim", "--speed", "0"])
        assert exc.value.code == 2

    def test_that_the_console_script_runs_as_a_module(self) -> None:
        out = subprocess.run([sys.executable, "-m", "gcs", "--help"], capture_output=True, text=True, check=True)
        assert "scenario" in out.stdout and "identify" in out.stdout

    @pytest.mark.parametrize("spec", ["sim", "none", "realsense", "realsense:ab_12-3", "replay:/tmp/log"])
    def test_that_the_camera_grammar_accepts_every_source(self, spec: str) -> None:
        assert cli.build_parser().parse_args(["run", "m.yaml", "--camera", spec]).camera == spec

    @pytest.mark.parametrize("spec", ["webcam", "realsense:", "replay:", "sim ", "none\n"])
    def test_that_another_camera_source_is_a_usage_error(self, spec: str, capsys: pytest.CaptureFixture[str]) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["run", "m.yaml", "--camera", spec])
        assert exc.value.code == ExitCode.BAD_INPUT
        assert "sim, none, realsense[:SERIAL] or replay:DIR" in capsys.readouterr().err


class TestRunOptions:
    def test_that_run_options_are_the_parsed_command_line(self) -> None:
        ns = cli.build_parser().parse_args(["run", "m.yaml", "--lockstep", "--seed", "3", "--autopilot", "px4",
                                            "--camera", "none", "--view", "--target-system", "2"])
        assert RunOptions.from_namespace(ns) == RunOptions(Path("m.yaml"), lockstep=True, seed=3, autopilot="px4",
                                                           camera="none", view="", target_system=2)

    def test_that_every_run_option_is_an_argument_of_run(self) -> None:
        ns = cli.build_parser().parse_args(["run", "m.yaml"])
        assert {f.name for f in dataclasses.fields(RunOptions)} <= set(vars(ns))

    def test_that_replace_returns_a_new_copy(self) -> None:
        given = RunOptions(Path("m.yaml"))
        changed = given.replace(seed=7)
        assert (given.seed, changed.seed, changed.mission) == (0, 7, Path("m.yaml"))

    def test_that_an_unknown_autopilot_exits_2_naming_the_choices(self, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
        rc = cli.main(["run", str(SHORT), "--autopilot", "nope", "--log-dir", str(tmp_path / "log")])
        assert rc == ExitCode.BAD_INPUT
        err = capsys.readouterr().err
        assert "--autopilot" in err and "'nope'" in err and "px4" in err
        assert not (tmp_path / "log").exists()  # refused before anything flew
