"""The GCS finds and watches the gripper as a component of its own: the real gripper node (virtual backend)
and a scripted autopilot on real UDP, the GCS's Vehicle proxy and state tracker."""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import AsyncIterator

import pytest
from test_vehicle_commands import ScriptedAutopilot

from gcs.link import CommandRejected, MavConnection, UdpTransport, open_transport
from gcs.link.watchdog import LinkWatchdog
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleStateTracker
from gripper_node.node import NodeConfig
from gripper_node.runner import VirtualBackend, open_node
from gripper_node.virtual import VirtualPayload
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec


class Hub(asyncio.DatagramProtocol):
    """What mavlink-router does for us here: every datagram goes to every other endpoint heard."""

    def __init__(self) -> None:
        self.peers: set[tuple[str, int]] = set()
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:  # type: ignore[no-untyped-def]
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.peers.add(addr)
        assert self.transport is not None
        for p in self.peers - {addr}:
            self.transport.sendto(data, p)


@contextlib.asynccontextmanager
async def vehicle_autopilot_gripper() -> AsyncIterator[tuple[Vehicle, MavConnection, asyncio.Event]]:
    hub_t, _ = await asyncio.get_running_loop().create_datagram_endpoint(Hub, local_addr=("127.0.0.1", 0))
    host, port = hub_t.get_extra_info("sockname")[:2]
    gcs_t = await open_transport(f"udpout:{host}:{port}")
    ap_t = await UdpTransport.open(local=("127.0.0.1", 0), remote=(host, port))
    ap_conn = MavConnection(ap_t, system_id=1, component_id=1, heartbeat_rate_hz=10,
                            heartbeat_factory=lambda: ap.heartbeat())
    ap = ScriptedAutopilot(ap_conn)
    ap_conn.add_listener(ap.on_message)
    node = await open_node(f"udpout:{host}:{port}", VirtualBackend(VirtualPayload(0.0, 0.0), noise_n=0.0),
                           NodeConfig(system_id=1))
    stop = asyncio.Event()
    task = asyncio.create_task(node.run(stop))
    async with ap_conn, MavConnection(gcs_t) as gcs:
        vehicle = Vehicle(gcs, command_timeout_s=0.3, command_retries=3, in_progress_timeout_s=2.0)
        await vehicle.wait_connected(timeout_s=5)
        try:
            yield vehicle, ap_conn, stop
        finally:
            stop.set()
            await asyncio.gather(task, return_exceptions=True)
            await node.aclose()
            await vehicle.aclose()
            hub_t.close()


async def _until(pred, timeout_s: float = 5.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not pred():
        assert time.monotonic() < deadline, "condition not reached in time"
        await asyncio.sleep(0.02)


async def test_the_gcs_finds_the_gripper_by_its_heartbeat_and_addresses_it() -> None:
    async with vehicle_autopilot_gripper() as (vehicle, ap, _):
        watch = vehicle.tracker.gripper_watch
        await _until(lambda: watch.component_id == contract.COMPONENT_ID and watch.statuses > 10)
        assert not watch.served_by_autopilot and vehicle.autopilots.keys() == {(1, 1)}   # one vehicle
        g = vehicle.state.gripper
        assert math.isnan(g.force_n) and g.flags & mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT   # no telemetry yet
        with pytest.raises(CommandRejected) as info:               # UG_GRIPPER_COMMAND to component 158
            await vehicle.gripper("tare")
        assert info.value.result == mav.MAV_RESULT_DENIED          # a tare on a dead cell
        ap.send(ap.mav.local_position_ned_encode(1000, 5.0, 5.0, -1.0, 0, 0, 0))   # the node hears it too
        await _until(lambda: math.isfinite(vehicle.state.gripper.force_n))
        await vehicle.gripper("tare")
        await _until(lambda: vehicle.state.gripper.last_action == mav.UG_GRIPPER_ACTION_TARE)
        await vehicle.gripper("open", via="do_gripper")            # DO_GRIPPER acked by the gripper itself
        g = vehicle.state.gripper
        assert g.state == mav.UG_GRIPPER_STATE_OPEN and g.flags == mav.UG_GRIPPER_FLAGS_SIMULATED


async def test_the_grippers_silence_is_judged_apart_from_the_autopilots() -> None:
    async with vehicle_autopilot_gripper() as (vehicle, _, stop):
        tracker = vehicle.tracker
        await _until(lambda: tracker.gripper_watch.statuses > 10)
        ap_dog = LinkWatchdog(1.0, tracker.heard, time.monotonic())
        grip_dog = LinkWatchdog(contract.STATUS_LOST_S, tracker.gripper_watch.heard, time.monotonic())
        stop.set()                                                 # the gripper node dies
        await asyncio.sleep(0.1)                                   # its last datagrams arrive
        grip_dog.update(tracker.gripper_watch.heard, time.monotonic())
        ap_dog.update(tracker.heard, time.monotonic())
        await asyncio.sleep(contract.STATUS_LOST_S + 0.3)
        assert grip_dog.update(tracker.gripper_watch.heard, time.monotonic())
        assert not ap_dog.update(tracker.heard, time.monotonic())  # the autopilot is still heard


def test_a_gripper_status_neither_moves_vehicle_time_nor_counts_as_the_autopilot() -> None:
    tracker = VehicleStateTracker()
    ap, grip = MavCodec(1, 1), MavCodec(1, contract.COMPONENT_ID)
    gcs = MavCodec(255, 190)

    def feed(codec: MavCodec, msg: mav.MAVLink_message) -> None:
        for m in gcs.feed(codec.encode(msg)):
            tracker.handle(m)

    feed(ap, ap.mav.local_position_ned_encode(2000, 0, 0, 0, 0, 0, 0))
    feed(grip, grip.mav.heartbeat_encode(mav.MAV_TYPE_GRIPPER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 3))
    heard = tracker.heard
    feed(grip, grip.mav.ug_gripper_status_encode(99_000_000, math.nan, 1.0, 0.0, 0, 0, 0,
                                                  mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT))
    s = tracker.state
    assert (tracker.heard, s.t_s, s.gripper.t_s) == (heard, 2.0, 2.0)     # stamped at arrival, vehicle time
    assert math.isnan(s.gripper.force_n) and s.gripper.flags == mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT
    feed(grip, grip.mav.ug_gripper_status_encode(99_010_000, math.nan, 1.0, 0.0, 0, 0, 0, 0))   # NaN, no flag
    assert tracker.rejected == {"UG_GRIPPER_STATUS": 1}
    other = MavCodec(1, 77)
    feed(other, other.mav.ug_gripper_status_encode(1, 5.0, 1.0, 0.0, 0, 0, 0))    # not the gripper: ignored
    assert tracker.state.gripper.flags == mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT
