"""Every `aerograsp` command's --help says what it does, lists its exit codes and shows an example."""

from __future__ import annotations

import argparse
import re

import pytest

from gcs import cli
from gcs.cli_help import COMMANDS


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_every_subcommand_has_a_help_entry_and_every_entry_a_subcommand() -> None:
    names = set(_subparsers(cli.build_parser()))
    assert names == set(COMMANDS) - {"aerograsp"}
    assert set(cli.HANDLERS) == names


@pytest.mark.parametrize("name", sorted(set(COMMANDS) - {"aerograsp"}))
def test_the_help_has_a_description_exit_codes_and_an_example(name: str) -> None:
    sub = _subparsers(cli.build_parser())[name]
    text = sub.format_help()
    assert sub.description
    assert " ".join(sub.description.split(".")[0].split()) in " ".join(text.split())
    codes = text.split("exit codes:", 1)
    assert len(codes) == 2, text
    listed = re.findall(r"^\s+([0-3])\s+\S", codes[1].split("example:")[0], re.M)
    assert "0" in listed and len(listed) == len(set(listed)) >= 2
    example = text.split("example:", 1)[1]
    assert f"aerograsp {name}" in example
    assert "\n  aerograsp" in example  # the formatter kept the line breaks


def test_the_top_level_help_lists_the_exit_codes() -> None:
    text = cli.build_parser().format_help()
    assert "exit codes:" in text and "3  link failure" in text and "example:" in text
    for name in COMMANDS:
        if name != "aerograsp":
            assert name in text


def test_the_examples_name_real_options() -> None:
    parser = cli.build_parser()
    for name, h in COMMANDS.items():
        for line in h.examples:
            argv = line.split("#")[0].split("&&")[0].split()[1:]
            if name == "aerograsp" or not argv or argv[0] != name:
                continue
            parser.parse_args(argv)  # SystemExit (usage error) fails the test


def test_python_m_hil_sim_help_has_the_same_sections() -> None:
    from hil_sim.server.cli import build_parser

    text = build_parser().format_help()
    assert "PX4 SITL" in text and "exit codes:" in text and "  3  a port" in text
    assert "\n  python -m hil_sim " in text.split("example:", 1)[1]


@pytest.mark.parametrize("name", sorted(set(COMMANDS) - {"aerograsp"}))
def test_every_argument_says_what_it_is(name: str) -> None:
    sub = _subparsers(cli.build_parser())[name]
    silent = [a.dest for a in sub._actions if not isinstance(a, argparse._HelpAction) and not a.help]
    assert silent == []
