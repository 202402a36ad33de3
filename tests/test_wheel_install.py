"""Done-when of issue 26: a wheel, installed with no extras into a fresh venv, is a working ground station.

Builds the wheel (`pip wheel --no-deps`), makes a fresh venv and `pip install`s only the wheel (its
dependencies come from the package index), then as a new user would: `aerograsp --help`, `aerograsp
examples --copy`, `aerograsp validate` on a copied example, and `aerograsp run EXAMPLE --connect
udpout:127.0.0.1:9` (nothing listens) up to the link error: exit 3, no traceback, no pybullet needed.
Then `pip install 'WHEEL[sim]'` adds the simulator and the same example garage flies (lockstep) to
exit 0. Takes ~3-6 minutes (downloads, the garage flight); the compiled MPC is reused from the cache.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# the dead-link run connects to the camera stream's default port as a client: keep apart from the sims
pytestmark = [pytest.mark.slow, pytest.mark.px4_ports]


def _run(cmd: list[str], *, cwd: Path, timeout: float, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _ok(proc: subprocess.CompletedProcess[str]) -> str:
    assert proc.returncode == 0, f"{proc.args}\nrc={proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_a_wheel_without_extras_connects_and_with_sim_flies_the_garage(tmp_path: Path) -> None:
    # outside the checkout, with nothing of it on the path: only what the wheel installed can run
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    wheels = tmp_path / "wheels"
    _ok(_run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(ROOT)],
             cwd=tmp_path, timeout=300, env=env))
    (wheel,) = wheels.glob("aerograsp-*.whl")

    venv = tmp_path / "venv"
    _ok(_run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path, timeout=120, env=env))
    pip, aerograsp, py = venv / "bin" / "pip", venv / "bin" / "aerograsp", venv / "bin" / "python"
    _ok(_run([str(pip), "install", "-q", str(wheel)], cwd=tmp_path, timeout=900, env=env))

    assert "pybullet" not in _ok(_run([str(pip), "list"], cwd=tmp_path, timeout=120, env=env)).lower()
    assert "mavsdk" not in _ok(_run([str(pip), "list"], cwd=tmp_path, timeout=120, env=env)).lower()
    assert "usage: aerograsp" in _ok(_run([str(aerograsp), "--help"], cwd=tmp_path, timeout=60, env=env))

    work = tmp_path / "work"
    _ok(_run([str(aerograsp), "examples", "--copy", str(work)], cwd=tmp_path, timeout=60, env=env))
    garage = work / "parking_garage.yaml"
    assert "parking_garage" in _ok(_run([str(aerograsp), "validate", str(garage)], cwd=tmp_path, timeout=60, env=env))

    dead = _run([str(aerograsp), "run", str(garage), "--connect", "udpout:127.0.0.1:9", "--no-plots",
                 "--log-dir", str(tmp_path / "dead")], cwd=tmp_path, timeout=120, env=env)
    assert dead.returncode == 3, f"rc={dead.returncode}\n{dead.stdout[-2000:]}\n{dead.stderr[-2000:]}"
    assert "Traceback" not in dead.stdout + dead.stderr and "link failure" in dead.stdout + dead.stderr

    _ok(_run([str(pip), "install", "-q", f"{wheel}[sim]"], cwd=tmp_path, timeout=900, env=env))
    summary = tmp_path / "fly" / "summary.json"
    fly = _run([str(aerograsp), "run", str(garage), "--no-plots", "--log-dir", str(tmp_path / "fly"),
                "--summary", str(summary)], cwd=tmp_path, timeout=900, env=env)
    _ok(fly)
    s = json.loads(summary.read_text())
    assert s["success"] is True and s["delivered"] is True
    # the installed package is the one that flew, not the checkout
    where = _ok(_run([str(py), "-c", "import gcs; print(gcs.__file__)"], cwd=tmp_path, timeout=60, env=env))
    assert str(venv) in where
