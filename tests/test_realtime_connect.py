"""Issue 13 item 9: the real-time path. `aerograsp sim` in its own process, `aerograsp run --connect` against it.

The simulator runs in real time with two MAVLink links: one for the GCS, one for a third-party client
(pymavlink, as a pilot's ground station would be). The vehicle boots 30 m from the world origin
(tests/data/missions/realtime_short.yaml), so the frame anchoring is flown too. Slow: minutes of wall time.
"""

from __future__ import annotations

import contextlib
import json
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from pymavlink import mavutil

from aerocommon.px4 import Px4Mode
from gcs.link.identity import GROUND_STATION

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "tests" / "data" / "missions" / "realtime_short.yaml"
GCS_SYSID = GROUND_STATION.system_id  # aerograsp is not QGroundControl (255)

pytestmark = pytest.mark.slow


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _mission(tmp: Path, faults: dict[str, Any] | None = None, name: str = "m") -> Path:
    data = yaml.safe_load(MISSION.read_text())
    if faults:
        data["sim"]["faults"] = faults
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@contextlib.contextmanager
def _sim(mission: Path, gcs_port: int, pilot_port: int) -> Iterator[subprocess.Popen[str]]:
    """`aerograsp sim` in real time, listening for the GCS and for a third-party client."""
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "sim", str(mission), "--listen", f"udpin:127.0.0.1:{gcs_port}",
                             "--listen", f"udpin:127.0.0.1:{pilot_port}"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "MAVLink system" in line or not line:
                break
        assert proc.poll() is None, "the simulator did not start"
        threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
        yield proc
    finally:
        proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=20)
        if proc.poll() is None:
            proc.kill()


def _run(tmp: Path, mission: Path, gcs_port: int, name: str = "run") -> tuple[subprocess.Popen[str], Path, Path]:
    log_dir, summary = tmp / f"{name}-log", tmp / f"{name}.json"
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "run", str(mission), "--connect", f"udpout:127.0.0.1:{gcs_port}",
                             "--log-dir", str(log_dir), "--summary", str(summary), "--no-plots"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, log_dir, summary


def _finish(proc: subprocess.Popen[str], summary: Path, timeout_s: float = 400) -> tuple[int, dict[str, Any], str]:
    _, err = proc.communicate(timeout=timeout_s)
    data = json.loads(summary.read_text()) if summary.is_file() else {}
    return proc.returncode, data, err


class _Pilot:
    """A third-party ground station (pymavlink) on the simulator's second link."""

    def __init__(self, port: int) -> None:
        self.mav = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=42, source_component=191,
                                              dialect="common")

    def heartbeat(self) -> None:
        self.mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def vehicle_heartbeat(self, timeout_s: float = 2.0) -> Any:
        """The vehicle's newest HEARTBEAT: what queued up in the socket meanwhile is read first and only
        the latest kept (the first one in the buffer can be seconds old)."""
        self.heartbeat()
        newest = None
        while (m := self.mav.recv_match(type="HEARTBEAT", blocking=False,
                                        condition="HEARTBEAT.get_srcSystem() == 1 and HEARTBEAT.get_srcComponent() == 1")) is not None:
            newest = m
        if newest is not None:
            return newest
        return self.mav.recv_match(type="HEARTBEAT", blocking=True, timeout=timeout_s,
                                   condition="HEARTBEAT.get_srcSystem() == 1 and HEARTBEAT.get_srcComponent() == 1")

    def heartbeat_after(self, seconds: float) -> Any:
        """Read everything for ``seconds`` and return the vehicle's last HEARTBEAT of that window."""
        newest = None
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.heartbeat()
            m = self.mav.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5,
                                    condition="HEARTBEAT.get_srcSystem() == 1 and HEARTBEAT.get_srcComponent() == 1")
            if m is not None:
                newest = m
        return newest

    def wait_mode(self, mode: Px4Mode, armed: bool, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            hb = self.vehicle_heartbeat()
            if hb is not None and hb.custom_mode == mode.custom_mode and bool(hb.base_mode & 128) == armed:
                return True
        return False

    def set_mode(self, mode: Px4Mode) -> None:
        self.mav.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1 | 128, mode.main_mode,
                                       mode.sub_mode, 0, 0, 0, 0)


def _tlog(path: Path) -> list[Any]:
    log = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while (m := log.recv_match()) is not None:
        if m.get_type() != "BAD_DATA":
            out.append(m)
    return out


_OUR_CONTROL = ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET", "COMMAND_LONG")


class TestRealTime:
    def test_that_a_short_mission_flies_to_success_against_the_simulator_process(self, tmp_path: Path) -> None:
        gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
        mission = _mission(tmp_path)
        with _sim(mission, gcs_port, pilot_port):
            proc, log_dir, summary = _run(tmp_path, mission, gcs_port)
            rc, s, err = _finish(proc, summary)
        assert rc == 0, err[-3000:]
        assert s["success"] and s["abort_kind"] is None and s["metrics_source"] == "vehicle_estimate"
        assert s["collisions"] is None  # a connected run cannot know it
        pre = json.loads((log_dir / "preflight.json").read_text())
        assert pre["target"] == [1, 1] and pre["problems"] == []

    def test_that_the_mission_succeeds_with_5_percent_packet_loss(self, tmp_path: Path) -> None:
        gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
        mission = _mission(tmp_path, {"uplink_loss": 0.05, "downlink_loss": 0.05}, name="lossy")
        with _sim(mission, gcs_port, pilot_port):
            proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="lossy")
            rc, s, err = _finish(proc, summary)
        assert rc == 0, err[-3000:]
        assert s["success"]
        beats = [m._timestamp for m in _tlog(log_dir / "flight.tlog") if m.get_type() == "HEARTBEAT"
                 and m.get_srcSystem() == 1 and m.get_srcComponent() == 1]  # the autopilot's, not the gripper's
        expected = beats[-1] - beats[0] + 1.0  # the vehicle's heartbeat is 1 Hz
        print(f"vehicle heartbeats received: {len(beats)} of about {expected:.0f}")  # ~5 % fewer (measured 81/82)
        assert len(beats) <= expected + 0.5

    def test_that_a_pilot_takeover_mid_flight_is_yielded_to_within_half_a_second(self, tmp_path: Path) -> None:
        gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
        mission = _mission(tmp_path, name="takeover")
        with _sim(mission, gcs_port, pilot_port):
            pilot = _Pilot(pilot_port)
            proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="takeover")
            assert pilot.wait_mode(Px4Mode.OFFBOARD, armed=True, timeout_s=120), "the GCS never took control"
            time.sleep(4.0)  # mid-flight: climbing or approaching
            pilot.set_mode(Px4Mode.POSCTL)
            rc, s, err = _finish(proc, summary)
            hb = pilot.heartbeat_after(3.0)
        assert rc == 1, err[-3000:]
        # the "pilot" here is a second MAVLink client's DO_SET_MODE: issue 23 reports it from that evidence
        assert s["abort_kind"] == "ground_station_takeover" and s["aborted_reason"].startswith("ground station takeover")
        assert hb is not None and hb.custom_mode == Px4Mode.POSCTL.custom_mode  # the GCS never switched back
        msgs = _tlog(log_dir / "flight.tlog")
        t_mode = next(m._timestamp for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1
                      and m.custom_mode == Px4Mode.POSCTL.custom_mode)
        ours_after = [m for m in msgs if m.get_srcSystem() == GCS_SYSID and m.get_type() in _OUR_CONTROL
                      and m._timestamp >= t_mode]
        ours_before = [m for m in msgs if m.get_srcSystem() == GCS_SYSID and m.get_type() in _OUR_CONTROL[:2]
                       and t_mode - 0.5 < m._timestamp < t_mode]
        assert len(ours_before) > 10  # the GCS was flying the vehicle up to the takeover
        latency = max((m._timestamp for m in ours_after), default=t_mode) - t_mode
        print(f"yield latency from the POSCTL heartbeat: {latency * 1e3:.0f} ms, {len(ours_after)} messages after it")
        assert latency < 0.5
        assert not [m for m in ours_after if m.get_type() == "COMMAND_LONG"]  # no mode request, no arm, no LAND

    def test_that_a_link_drop_leaves_it_to_the_autopilot_failsafe_and_control_is_not_resumed(self, tmp_path: Path) -> None:
        gcs_port, pilot_port = _free_udp_port(), _free_udp_port()
        mission = _mission(tmp_path, {"link_drop_start_s": 14.0, "link_drop_duration_s": 8.0}, name="drop")
        with _sim(mission, gcs_port, pilot_port):
            pilot = _Pilot(pilot_port)
            proc, log_dir, summary = _run(tmp_path, mission, gcs_port, name="drop")
            rc, s, err = _finish(proc, summary)
            held = pilot.wait_mode(Px4Mode.AUTO_LOITER, armed=True, timeout_s=20)  # after the link returned
            time.sleep(3.0)
            hb = pilot.vehicle_heartbeat()
        assert rc == 3, err[-3000:]
        assert s["abort_kind"] == "link_lost" and s["aborted_reason"].startswith("link lost")
        assert held, "PX4's offboard-loss failsafe did not hold the vehicle"
        assert hb is not None and hb.custom_mode != Px4Mode.OFFBOARD.custom_mode  # nobody resumed external control
        assert (log_dir / "flight.tlog").stat().st_size > 0
