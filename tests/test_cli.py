"""The `aerograsp` command line: contract of DESIGN.md (subcommands, version, exit codes)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gcs import cli


class TestCli:
    def test_that_version_prints_the_package_version(self, capsys: pytest.CaptureFixture[str]) -> None:
        with pytest.raises(SystemExit) as exc:
            cli.main(["--version"])
        assert exc.value.code == 0
        assert capsys.readouterr().out.startswith("aerograsp ")

    @pytest.mark.parametrize("command", ["run", "sim", "validate", "scenario", "identify", "plot"])
    def test_that_every_design_subcommand_is_registered(self, command: str) -> None:
        parser = cli.build_parser()
        sub = next(a for a in parser._actions if a.dest == "command")
        assert command in sub.choices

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
