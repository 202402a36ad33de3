"""A tlog written during a link session reads back with pymavlink with every message in it."""

from __future__ import annotations

import asyncio
import os
import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.link import MavConnection, TlogWriter, use_dialect_in_mavutil
from gcs.link.testing import MemoryLink
from mavlink_dialect.codec import dialect


@pytest.fixture(name="mavutil_dialect")
def fixture_mavutil_dialect():
    saved = mavutil.mavlink, mavutil.current_dialect
    use_dialect_in_mavutil()
    yield
    mavutil.mavlink, mavutil.current_dialect = saved


def _read_all(path: Path) -> list:
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    log.close()
    return out


def _key(m) -> tuple:
    return (m.get_type(), m.get_srcSystem(), m.get_srcComponent(), m.get_seq())


async def _session(tlog_path: Path, signing_key: bytes | None = None) -> tuple[list, list]:
    """A GCS logging to tlog_path talks to a peer; return (sent by gcs, received by gcs)."""
    a, b = MemoryLink.pair()
    sent, received = [], []
    async with MavConnection(a, system_id=1, component_id=1, heartbeat_rate_hz=None, signing_key=signing_key) as sim, \
            MavConnection(b, heartbeat_rate_hz=None, tlog=tlog_path, signing_key=signing_key) as gcs:
        gcs.add_listener(received.append)
        for i in range(20):
            sim.send(sim.mav.ug_gripper_status_encode(i * 10_000, 0.1 * i, 1.0, 0.0, 0, 0, 0))
            sim.send(sim.mav.local_position_ned_encode(i * 10, 0.1 * i, 0.0, -1.0, 0.0, 0.0, 0.0))
            for msg in (gcs.mav.ug_gripper_command_encode(1, 1, dialect.UG_GRIPPER_ACTION_CLOSE),
                        gcs.mav.heartbeat_encode(6, 8, 0, 0, 4)):
                gcs.send(msg)
                sent.append(msg)
        sim.send(sim.mav.heartbeat_encode(2, 12, 1, 0, 3))
        await gcs.wait_for("HEARTBEAT", timeout_s=5)
    return sent, received


class TestTlog:
    async def test_that_every_message_in_and_out_reads_back_with_mavutil(self, tmp_path, mavutil_dialect) -> None:
        path = tmp_path / "logs" / "flight.tlog"
        sent, received = await _session(path)
        logged = _read_all(path)
        assert len(received) == 41 and len(sent) == 40
        assert Counter(map(_key, logged)) == Counter(map(_key, sent + received))
        statuses = [m for m in logged if m.get_type() == "UG_GRIPPER_STATUS"]
        assert [m.time_usec for m in statuses] == [i * 10_000 for i in range(20)]
        assert all(m._timestamp > 1.6e9 for m in logged)  # UNIX seconds from the record stamps

    async def test_that_signed_frames_are_logged_whole_and_still_read_back(self, tmp_path, mavutil_dialect) -> None:
        path = tmp_path / "signed.tlog"
        sent, received = await _session(path, signing_key=bytes(32))
        assert Counter(map(_key, _read_all(path))) == Counter(map(_key, sent + received))

    def test_that_records_are_big_endian_microseconds_then_the_raw_frame_and_flushed(self, tmp_path) -> None:
        path = tmp_path / "x.tlog"
        with TlogWriter(path) as w:
            w.write(b"\xfd\x01frame", t_s=1.5)
            assert path.read_bytes() == struct.pack(">Q", 1_500_000) + b"\xfd\x01frame"  # already on disk
            w.write(b"\xfe", t_s=2.0)
        assert path.read_bytes()[-9:] == struct.pack(">Q", 2_000_000) + b"\xfe"

    async def test_that_mavlogdump_lists_the_logged_types(self, tmp_path) -> None:
        path = tmp_path / "dump.tlog"
        await _session(path)
        tool = Path(sys.executable).with_name("mavlogdump.py")
        if not tool.exists():
            pytest.skip("mavlogdump.py is not installed next to the interpreter")
        env = dict(os.environ, MAVLINK20="1")
        out = await asyncio.to_thread(subprocess.run, [sys.executable, str(tool), "--types", "HEARTBEAT,LOCAL_POSITION_NED", str(path)],
                                      capture_output=True, text=True, env=env, timeout=60)
        assert out.returncode == 0, out.stderr
        lines = out.stdout.splitlines()
        assert sum("LOCAL_POSITION_NED" in ln for ln in lines) == 20
        assert sum("HEARTBEAT" in ln for ln in lines) == 21
