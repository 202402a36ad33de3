"""pybullet's C-level banners stay off the console and go to the log at DEBUG (hil_sim.physics.bullet)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BANNERS = ("pybullet build time", "EGL device choice", "Destroy EGL OpenGL window")

# A real process: import, connect, load the EGL renderer (as the camera does), unload, disconnect.
SCRIPT = """
import logging, sys
if sys.argv[1] == "debug":
    logging.basicConfig(level=logging.DEBUG, stream=sys.stderr, format="LOG %(name)s %(message)s")
from hil_sim.px4.vehicle import px4_simulation
sim = px4_simulation(egl=True)
print("egl", sim.egl_loaded, flush=True)
sim.close()
print("done", flush=True)
"""


def _run(mode: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", SCRIPT, mode], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=120)


def test_no_banner_reaches_stdout_or_stderr() -> None:
    proc = _run("quiet")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "done" in proc.stdout
    for banner in BANNERS:
        assert banner not in proc.stdout and banner not in proc.stderr, banner


def test_the_banners_are_in_the_debug_log() -> None:
    proc = _run("debug")
    assert proc.returncode == 0, proc.stderr[-2000:]
    logged = [ln for ln in proc.stderr.splitlines() if ln.startswith("LOG hil_sim.physics.bullet")]
    assert any("import pybullet printed: pybullet build time" in ln for ln in logged), proc.stderr[-2000:]
    if "egl True" in proc.stdout:
        assert any("EGL" in ln for ln in logged)
