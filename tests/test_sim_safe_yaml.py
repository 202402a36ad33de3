"""``python -m hil_sim MISSION``: the simulator reads mission files through the neutral hardened loader."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from aerocommon.safe_yaml import YamlInputError
from hil_sim.server.cli import load_sim_config

BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))

HOSTILE = {
    "alias bomb": (BOMB, "alias bomb"),
    "duplicate key": ("sim:\n  physics:\n    physics_hz: 500\n    physics_hz: 1000\n", "duplicate key"),
    "infinite value": ("sim:\n  physics:\n    physics_hz: .inf\n", "finite"),
    "overflowing literal": ("sim:\n  physics:\n    physics_hz: 1e400\n", "finite"),
    "deep nesting": ("sim: " + "[" * 200 + "]" * 200 + "\n", "nested deeper"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_mission_refused_by_the_simulator_loader(tmp_path: Path, name: str) -> None:
    text, rule = HOSTILE[name]
    f = tmp_path / "m.yaml"
    f.write_text(text)
    with pytest.raises(YamlInputError) as info:
        load_sim_config(f)
    assert str(f) in str(info.value) and rule in info.value.rule


def test_binary_file_named(tmp_path: Path) -> None:
    f = tmp_path / "m.yaml"
    f.write_bytes(b"sim:\n  seed: \xff\xfe\n")
    with pytest.raises(YamlInputError, match="not UTF-8"):
        load_sim_config(f)


def test_python_m_hil_sim_exits_2_naming_the_rule(tmp_path: Path) -> None:
    f = tmp_path / "bomb.yaml"
    f.write_text(BOMB)
    proc = subprocess.run([sys.executable, "-m", "hil_sim", str(f)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "alias bomb" in proc.stderr and str(f) in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_plain_sim_section_still_loads(tmp_path: Path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text("sim:\n  physics:\n    physics_hz: 1000\n")
    assert load_sim_config(f).physics.physics_hz == 1000
