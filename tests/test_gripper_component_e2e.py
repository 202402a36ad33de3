"""Issue 22 end to end: the gripper as its own MAVLink component, with an autopilot that serves no dialect.

In process (the bundled simulator's default topology) and, in real time, as three processes as on a
vehicle: `aerograsp sim --stock` (a PX4 without any gripper, standing in for SITL), `aerograsp gripper
--backend virtual` (the UG model and a load cell driven by the vehicle's telemetry) on the simulator's
second link, and `aerograsp run --connect` on its first; the simulator forwards between its links as
PX4 does (MAV_x_FORWARD). Slow: about a minute or two of wall time each.
"""

from __future__ import annotations

import collections
import contextlib
import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from test_realtime_connect import MISSION, _finish, _free_udp_port, _mission, _run

from hil_sim.config.sim import SimConfig
from hil_sim.physics.gripper import UgGripper
from hil_sim.physics.membrane import equilibrium_penetration
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect.codec import MavCodec

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _tlog_counts(path: Path) -> collections.Counter[tuple[str, int, int | None]]:
    """(type, source component, target component) of the gripper's traffic in a flight's tlog."""
    counts: collections.Counter[tuple[str, int, int | None]] = collections.Counter()
    for m in MavCodec(255, 190).feed(path.read_bytes()):
        if m.get_type() in ("UG_GRIPPER_STATUS", "UG_GRIPPER_COMMAND", "HEARTBEAT", "COMMAND_ACK"):
            counts[(m.get_type(), m.get_srcComponent(), getattr(m, "target_component", None))] += 1
    return counts


def _payload_in_local_frame(mission: Path) -> tuple[float, float, float]:
    """Where the payload stands in the autopilot's local frame (from where the vehicle booted), as an
    operator measures it for the virtual backend: the vehicle boots resting on its membrane."""
    cfg = SimConfig.model_validate(yaml.safe_load(mission.read_text())["sim"])
    load_n = cfg.vehicle.mass_kg * cfg.physics.gravity_m_s2
    boot_z = (cfg.vehicle.start_position_m[2] + cfg.gripper_mount.membrane_offset_m
              - equilibrium_penetration(UgGripper(cfg.gripper), cfg.gripper.travel_m, load_n))
    (x, y, z), (sx, sy, _) = cfg.payload.position_m, cfg.vehicle.start_position_m
    return x - sx, y - sy, z - boot_z


@contextlib.contextmanager
def _process(args: list[str], ready: str) -> Iterator[subprocess.Popen[str]]:
    proc = subprocess.Popen([sys.executable, "-m", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 60
        while ready and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if ready in line or not line:
                break
        assert proc.poll() is None, f"{args[:2]} did not start"
        threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
        yield proc
    finally:
        proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=20)
        if proc.poll() is None:
            proc.kill()


def test_in_process_the_gripper_is_its_own_component_and_the_mission_delivers(tmp_path: Path) -> None:
    log_dir, summary = tmp_path / "log", tmp_path / "s.json"
    r = subprocess.run([sys.executable, "-m", "gcs", "run", str(MISSION), "--lockstep", "--log-dir", str(log_dir),
                        "--summary", str(summary), "--no-plots"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(summary.read_text())
    assert s["success"] and s["delivered"]
    c = _tlog_counts(log_dir / "flight.tlog")
    grip = contract.COMPONENT_ID
    assert c[("UG_GRIPPER_STATUS", grip, None)] > 1000 and c[("UG_GRIPPER_STATUS", 1, None)] == 0
    assert c[("HEARTBEAT", grip, None)] > 10
    assert c[("UG_GRIPPER_COMMAND", 190, grip)] >= 2 and c[("COMMAND_ACK", grip, 190)] >= 2


def test_stock_sim_plus_gripper_node_plus_gcs_as_three_processes_deliver(tmp_path: Path) -> None:
    gcs_port, grip_port = _free_udp_port(), _free_udp_port()
    mission = _mission(tmp_path)
    # The virtual cell derives force from the *estimated* altitude: with the px4 preset's EKF noise
    # (centimetres a sample) a 4 N/mm filler reads spikes that the GCS rightly refuses (load cell
    # implausible). The ideal preset's estimate is the truth, so the modelled force matches the
    # simulated contact (docs/hardware.md: what the virtual backend cannot do).
    data = yaml.safe_load(mission.read_text())
    data["sim"]["realism"]["preset"] = "ideal"
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    px, py, pz = _payload_in_local_frame(mission)
    sim = ["gcs", "sim", str(mission), "--stock", "--listen", f"udpin:127.0.0.1:{gcs_port}",
           "--listen", f"udpin:127.0.0.1:{grip_port}"]
    node = ["gcs", "gripper", "--connect", f"udpout:127.0.0.1:{grip_port}", "--backend", "virtual",
            "--payload", f"{px:.4f},{py:.4f},{pz:.4f}", "--seed", "1"]
    with _process(sim, "MAVLink system"), _process(node, ""):
        proc, log_dir, summary = _run(tmp_path, mission, gcs_port)
        rc, s, err = _finish(proc, summary)
    assert rc == 0, err[-3000:]
    assert s["success"] and s["grasped"] and s["abort_kind"] is None
    c = _tlog_counts(log_dir / "flight.tlog")
    grip = contract.COMPONENT_ID
    assert c[("UG_GRIPPER_STATUS", grip, None)] > 1000 and c[("UG_GRIPPER_STATUS", 1, None)] == 0
    assert c[("UG_GRIPPER_COMMAND", 190, grip)] >= 2
