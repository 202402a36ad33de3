"""`aerograsp examples`: the shipped missions, listed and copied from the installed package."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from gcs.examples import copy_examples, main, shipped_examples
from gcs.mission.schema import load_mission

ROOT = Path(__file__).resolve().parents[1]


def test_the_shipped_examples_are_the_repository_missions() -> None:
    ex = shipped_examples()
    assert [e.file_name for e in ex] == sorted(p.name for p in (ROOT / "missions").glob("*.yaml"))
    garage = next(e for e in ex if e.file_name == "parking_garage.yaml")
    assert garage.name == "parking_garage" and "Fig. 10" in garage.summary
    assert garage.text() == (ROOT / "missions" / "parking_garage.yaml").read_text(encoding="utf-8")


def test_listing_names_each_file_and_how_to_copy(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argparse.Namespace(copy=None)) == 0
    out = capsys.readouterr().out
    assert all(e.file_name in out for e in shipped_examples()) and "--copy DIR" in out


def test_copy_writes_loadable_missions_and_never_overwrites(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dest = tmp_path / "my" / "missions"
    assert main(argparse.Namespace(copy=dest)) == 0
    copied = sorted(p.name for p in dest.glob("*.yaml"))
    assert copied == [e.file_name for e in shipped_examples()]
    assert load_mission(dest / "parking_garage.yaml").name == "parking_garage"
    (dest / "scenario1.yaml").write_text("mine\n")
    assert main(argparse.Namespace(copy=dest)) == 2
    assert "not overwritten" in capsys.readouterr().err and (dest / "scenario1.yaml").read_text() == "mine\n"
    written, skipped = copy_examples(dest, shipped_examples())
    assert written == [] and len(skipped) == len(copied)


def test_an_unwritable_destination_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(argparse.Namespace(copy=blocker / "sub")) == 2
    assert "cannot write" in capsys.readouterr().err
