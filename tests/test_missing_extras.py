"""Without the `sim` extra (no pybullet), commands that need the simulator say so (exit 2), the rest work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A real interpreter in which `import pybullet` fails as on a core-only install.
BLOCK = """
import importlib.abc, sys
class NoPybullet(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] == "pybullet":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, NoPybullet())
import importlib.util
_find = importlib.util.find_spec
importlib.util.find_spec = lambda name, *a: None if name.split(".")[0] == "pybullet" else _find(name, *a)
from gcs.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _aerograsp(*argv: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", BLOCK, *argv], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("argv", [
    ["run", "missions/scenario3.yaml", "--no-plots"],
    ["sim", "missions/scenario3.yaml"],
    ["campaign", "missions/scenario3.yaml", "--runs", "1", "--out", "{tmp}/camp"],
])
def test_simulator_commands_name_the_extra(argv: list[str], tmp_path: Path) -> None:
    proc = _aerograsp(*(a.replace("{tmp}", str(tmp_path)) for a in argv))
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "pip install 'aerograsp[sim]'" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "camp").exists()  # refused before anything was made


def test_validate_works_without_pybullet() -> None:
    proc = _aerograsp("validate", "missions/parking_garage.yaml")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "parking_garage" in proc.stdout
