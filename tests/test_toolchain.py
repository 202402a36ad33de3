"""The C compiler alpaqa needs is found like CMake finds it, and a missing one is exit 2 naming the fix."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from aerocommon.constants import ExitCode
from gcs import cli
from gcs.mpc import MpcBuildError
from gcs.mpc.toolchain import CompilerMissingError, find_c_compiler, require_c_compiler

ROOT = Path(__file__).resolve().parents[1]


def _fake_compiler(folder: Path, name: str) -> Path:
    exe = folder / name
    exe.write_text("#!/bin/sh\nexit 0\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def test_cc_on_path_is_found_first(tmp_path: Path) -> None:
    _fake_compiler(tmp_path, "clang")
    cc = _fake_compiler(tmp_path, "cc")
    assert find_c_compiler({"PATH": str(tmp_path)}) == str(cc)


def test_gcc_or_clang_is_enough(tmp_path: Path) -> None:
    clang = _fake_compiler(tmp_path, "clang")
    assert find_c_compiler({"PATH": str(tmp_path)}) == str(clang)


def test_cc_variable_wins_and_may_carry_flags(tmp_path: Path) -> None:
    _fake_compiler(tmp_path, "cc")
    mine = _fake_compiler(tmp_path, "mygcc")
    assert find_c_compiler({"PATH": str(tmp_path), "CC": "mygcc -m64"}) == str(mine)
    assert find_c_compiler({"PATH": "", "CC": str(mine)}) == str(mine)


def test_empty_path_names_what_to_install(tmp_path: Path) -> None:
    with pytest.raises(CompilerMissingError, match=r"none of cc, gcc, clang is on PATH.*apt-get install gcc.*xcode"):
        require_c_compiler({"PATH": str(tmp_path)})
    assert issubclass(CompilerMissingError, MpcBuildError)


def test_a_bad_cc_variable_is_named(tmp_path: Path) -> None:
    with pytest.raises(CompilerMissingError, match=r"\$CC is set to '/no/such/cc'"):
        require_c_compiler({"PATH": str(tmp_path), "CC": "/no/such/cc"})


def test_this_machine_has_one() -> None:
    # The suite compiles the MPC, so CI must have a compiler; a failure here explains the others.
    assert find_c_compiler() is not None


@pytest.mark.parametrize("argv", [["scenario", "1"], ["run", "missions/parking_garage.yaml"]])
def test_cli_exits_2_before_anything_runs(argv: list[str], monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    assert cli.main(argv) == ExitCode.BAD_INPUT
    err = capsys.readouterr().err
    assert "needs a C compiler" in err and "apt-get install gcc" in err and "xcode-select --install" in err


def test_cli_scenario_force_needs_no_compiler() -> None:
    args = cli.build_parser().parse_args(["scenario", "force"])
    assert not cli._needs_mpc(args)


def test_no_traceback_in_a_real_process(tmp_path: Path) -> None:
    env = {**os.environ, "CC": str(tmp_path / "no-cc"), "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "gcs", "scenario", "2"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "apt-get install gcc" in proc.stderr
