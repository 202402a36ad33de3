"""The standalone simulator's typed options: SimOptions from either command line, and the signing policy."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from gcs.cli import build_parser as aerograsp_parser
from hil_sim.server.cli import DEFAULT_CAMERA_PORT, SimOptions, build_parser, main
from hil_sim.server.signing import SIGN_ALWAYS, SIGN_NON_USB, signing_from_args, signing_from_options
from mavlink_dialect.codec import SigningKeyError

KEY = bytes(range(32))


def _key(tmp_path: Path) -> Path:
    path = tmp_path / "sim.key"
    path.write_bytes(KEY)
    path.chmod(0o600)
    return path


def test_that_python_m_hil_sim_options_are_read_once_into_sim_options(tmp_path: Path) -> None:
    key = _key(tmp_path)
    ns = build_parser().parse_args(["w.yaml", "--listen", "udpout:127.0.0.1:24540", "--listen", "tcpin:0.0.0.0:5760",
                                    "--lockstep", "--serial-pty", "--seed", "3", "--camera-port", "0",
                                    "--signing-key", str(key), "--require-signing"])
    assert SimOptions.from_namespace(ns) == SimOptions(
        mission=Path("w.yaml"), listen=("udpout:127.0.0.1:24540", "tcpin:0.0.0.0:5760"), speed=1.0, lockstep=True,
        serial_pty=True, camera_port=0, seed=3, signing_key=key, require_signing=True)


def test_that_aerograsp_sim_options_keep_the_defaults_it_has_no_flag_for() -> None:
    ns = aerograsp_parser().parse_args(["sim", "--speed", "4"])
    opts = SimOptions.from_namespace(ns)
    assert opts == SimOptions(speed=4.0)  # no mission, PX4 SITL's links, real time x 4
    assert opts.camera_port == DEFAULT_CAMERA_PORT  # `aerograsp sim` has no --camera-port


def test_that_a_given_none_camera_port_means_no_camera_stream() -> None:
    assert SimOptions.from_namespace(argparse.Namespace(camera_port=None)).camera_port is None


def test_that_signing_from_options_sets_mav_sign_cfg(tmp_path: Path) -> None:
    off = signing_from_options(None, False)
    assert not off.active and off.mode == SIGN_NON_USB
    key = _key(tmp_path)
    required = signing_from_options(key, True)
    assert required.active and required.key == KEY and required.mode == SIGN_ALWAYS
    assert signing_from_options(key, False).mode == SIGN_NON_USB  # signed, unsigned accepted on the pty
    with pytest.raises(SigningKeyError):
        signing_from_options(tmp_path / "missing.key", False)


def test_that_signing_from_args_reads_a_run_namespace(tmp_path: Path) -> None:
    key = _key(tmp_path)
    ns = aerograsp_parser().parse_args(["run", "m.yaml", "--signing-key", str(key), "--require-signing"])
    s = signing_from_args(ns)
    assert s.key == KEY and s.mode == SIGN_ALWAYS
    assert not signing_from_args(argparse.Namespace()).active  # neither option present: signing off


def test_that_main_refuses_a_bad_mission_before_opening_anything(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim:\n  vehicle: {mass_kg: 4.0}\n")
    assert main(SimOptions(mission=bad)) == 2
    assert "max thrust" in capsys.readouterr().err
    ns = build_parser().parse_args([str(bad)])
    assert main(ns) == 2  # the namespace form, as gcs.composition calls it
