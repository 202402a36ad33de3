"""The gripper node end to end on real IO: a real pty that plays the microcontroller (the protocol of
firmware/ug_gripper/ug_gripper.ino) and a real UDP socket on 127.0.0.1 that plays the autopilot and the GCS."""

from __future__ import annotations

import asyncio
import math
import os
import socket
import subprocess
import sys
import tty
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from gripper_node.mcu import checksum, frame
from gripper_node.node import NodeConfig
from gripper_node.runner import NodeRun, SerialBackend, open_node
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class FakeMcu:
    """The firmware's behaviour on the master side of a pty: 100 Hz samples, beta first order (fast T)."""

    fd: int
    t_s: float = 0.05                 # beta time constant, fast for the test
    force_n: float = 0.0
    beta: float = 1.0
    valve: int = 0
    bias_n: float = 0.0
    alive: bool = True
    cell_dead: bool = False
    garbage: bool = False
    received: list[str] = field(default_factory=list)
    _buf: bytes = b""

    def on_readable(self) -> None:
        try:
            self._buf += os.read(self.fd, 4096)
        except OSError:
            return
        *lines, self._buf = self._buf.split(b"\n")
        for raw in lines:
            text = raw.decode("ascii", "replace").strip()
            if len(text) < 5 or checksum(text[1:-3]) != text[-2:]:
                continue
            cmd = text[1:-3]
            self.received.append(cmd)
            if not self.alive:
                continue
            if cmd in ("C", "O"):
                self.valve = int(cmd == "C")
            elif cmd == "T":
                self.bias_n = self.force_n
            self._write(frame(f"A,{cmd}"))

    def _write(self, data: bytes) -> None:
        try:
            os.write(self.fd, data)
        except OSError:
            pass

    async def run(self, ms: int = 0) -> None:
        while True:
            await asyncio.sleep(0.01)
            ms += 10
            target = 0.0 if self.valve else 1.0
            self.beta = target + (self.beta - target) * math.exp(-0.01 / self.t_s)
            if not self.alive:
                continue
            force = "nan" if self.cell_dead else f"{self.force_n - self.bias_n:.3f}"
            if self.garbage:
                self._write(b"\x00\x17~~#$S,1,2*ZZ\n$S,bad*" + checksum("S,bad").encode() + b"\n")
            self._write(frame(f"S,{ms},{force},{self.beta:.4f},{self.valve},0"))


class Peer:
    """One UDP socket that plays the autopilot (1/1) and a GCS (255/190)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.ap, self.gcs, self.rx = MavCodec(1, 1), MavCodec(255, 190), MavCodec(255, 190)
        self.node_addr: tuple[str, int] | None = None
        self.heard: list[MAVLinkMessage] = []
        self.gcs_alive = True

    def poll(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except BlockingIOError:
                return
            self.node_addr = addr
            self.heard += self.rx.feed(data)

    def send(self, codec: MavCodec, msg: MAVLinkMessage) -> None:
        if self.node_addr is not None:
            self.sock.sendto(codec.encode(msg), self.node_addr)

    async def heartbeats(self) -> None:
        while True:
            self.poll()
            self.send(self.ap, self.ap.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 3))
            if self.gcs_alive:
                self.send(self.gcs, self.gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4))
            await asyncio.sleep(0.1)

    async def wait(self, pred: Callable[[MAVLinkMessage], bool], timeout_s: float = 5.0) -> MAVLinkMessage:
        start = len(self.heard)
        deadline = asyncio.get_running_loop().time() + timeout_s
        while asyncio.get_running_loop().time() < deadline:
            self.poll()
            for m in self.heard[start:]:
                if pred(m):
                    return m
            start = len(self.heard)
            await asyncio.sleep(0.01)
        pytest.fail("no such message within the time-out")

    def last_status(self) -> MAVLinkMessage:
        self.poll()
        return [m for m in self.heard if m.get_type() == "UG_GRIPPER_STATUS"][-1]


def _ack(command: int, result: int) -> Callable[[MAVLinkMessage], bool]:
    return lambda m: m.get_type() == "COMMAND_ACK" and m.command == command and m.result == result


@dataclass
class Bench:
    mcu: FakeMcu
    peer: Peer
    node: NodeRun

    def ug(self, action: int) -> None:
        self.peer.send(self.peer.gcs, self.peer.gcs.mav.ug_gripper_command_encode(1, contract.COMPONENT_ID, action))


@pytest.fixture
async def bench() -> AsyncIterator[Bench]:
    master, slave = os.openpty()
    tty.setraw(master)
    mcu = FakeMcu(master)
    loop = asyncio.get_running_loop()
    loop.add_reader(master, mcu.on_readable)
    peer = Peer()
    node = await open_node(f"udpout:127.0.0.1:{peer.port}", SerialBackend(os.ttyname(slave), 115200),
                           NodeConfig(gcs_lost_s=0.5))
    stop = asyncio.Event()
    tasks = [asyncio.create_task(c) for c in (mcu.run(), peer.heartbeats(), node.run(stop))]
    try:
        await peer.wait(lambda m: m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GRIPPER)
        await peer.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS" and m.flags == 0)
        yield Bench(mcu, peer, node)
    finally:
        stop.set()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        await node.aclose()
        loop.remove_reader(master)
        os.close(master)
        os.close(slave)
        peer.sock.close()


async def test_grasp_release_and_tare_round_trip(bench: Bench) -> None:
    p = bench.peer
    hb = await p.wait(lambda m: m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GRIPPER)
    assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.autopilot) == (1, contract.COMPONENT_ID,
                                                                          mav.MAV_AUTOPILOT_INVALID)
    bench.mcu.force_n = 1.0
    bench.ug(mav.UG_GRIPPER_ACTION_TARE)
    await p.wait(_ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_ACCEPTED))
    await asyncio.sleep(0.05)
    assert abs(p.last_status().force) < 0.01 and p.last_status().last_action == mav.UG_GRIPPER_ACTION_TARE
    bench.ug(mav.UG_GRIPPER_ACTION_CLOSE)
    await p.wait(_ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_IN_PROGRESS))
    bench.mcu.force_n = 1.0 - 1.96                                      # lifted: the payload hangs
    await p.wait(_ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_ACCEPTED))
    st = await p.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS" and m.payload_attached == 1)
    assert st.state == mav.UG_GRIPPER_STATE_CLOSED and st.force == pytest.approx(-1.96, abs=0.01)
    release = p.gcs.mav.command_long_encode(1, contract.COMPONENT_ID, mav.MAV_CMD_DO_GRIPPER, 0, 1,
                                            mav.GRIPPER_ACTION_RELEASE, 0, 0, 0, 0, 0)
    p.send(p.gcs, release)
    await p.wait(_ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_IN_PROGRESS))
    await p.wait(_ack(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_ACCEPTED))
    assert p.last_status().state == mav.UG_GRIPPER_STATE_OPEN and p.last_status().payload_attached == 0
    assert [c for c in bench.mcu.received if c != "P"] == ["T", "C", "O"]


async def test_a_dead_mcu_is_reported_and_commands_are_refused(bench: Bench) -> None:
    p = bench.peer
    bench.mcu.alive = False
    st = await p.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS"
                      and m.flags & mav.UG_GRIPPER_FLAGS_CONTROLLER_LOST)
    assert math.isnan(st.force) and math.isnan(st.beta)
    await p.wait(lambda m: m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GRIPPER
                 and m.system_status == mav.MAV_STATE_CRITICAL)
    bench.ug(mav.UG_GRIPPER_ACTION_CLOSE)
    await p.wait(_ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_TEMPORARILY_REJECTED))
    bench.mcu.alive = True                                              # the MCU comes back
    await p.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS" and m.flags == 0)


async def test_garbage_lines_are_dropped_and_a_dead_cell_reads_nan(bench: Bench) -> None:
    p = bench.peer
    bench.mcu.garbage, bench.mcu.force_n = True, 0.7
    await asyncio.sleep(0.3)
    st = p.last_status()
    assert st.flags == 0 and st.force == pytest.approx(0.7, abs=0.01)
    mcu_link = bench.node.mcu
    assert mcu_link is not None and mcu_link[0].stats.bad_lines > 20
    bench.mcu.cell_dead = True
    st = await p.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS" and m.flags & mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT)
    assert math.isnan(st.force)
    bench.ug(mav.UG_GRIPPER_ACTION_TARE)
    await p.wait(_ack(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_DENIED))


async def test_losing_the_gcs_while_holding_keeps_the_gripper_closed(bench: Bench) -> None:
    p = bench.peer
    bench.ug(mav.UG_GRIPPER_ACTION_CLOSE)
    bench.mcu.force_n = -1.96
    await p.wait(lambda m: m.get_type() == "UG_GRIPPER_STATUS" and m.payload_attached == 1)
    p.gcs_alive = False
    text = await p.wait(lambda m: m.get_type() == "STATUSTEXT" and "GCS lost" in m.text)
    assert "holding" in text.text
    await asyncio.sleep(1.0)
    st = p.last_status()
    assert (st.state, st.payload_attached) == (mav.UG_GRIPPER_STATE_CLOSED, 1)
    assert "O" not in bench.mcu.received and bench.mcu.valve == 1


def test_the_cli_names_a_bad_backend_and_exits_2() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "gripper_node", "--connect", "udpout:127.0.0.1:14540",
                        "--backend", "usb:/dev/x"], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2 and "--backend" in r.stderr and "usb:/dev/x" in r.stderr
    r = subprocess.run([sys.executable, "-m", "gripper_node", "--connect", "udpout:127.0.0.1:14540",
                        "--backend", "virtual"], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2 and "--payload" in r.stderr
