"""The thin asyncio layer of the gripper node: bytes between the MAVLink network, the core and the MCU.

One transport to the vehicle's MAVLink network (any URL of :mod:`aerocommon.transport.url`), one
to the microcontroller for the ``serial`` backend; a 100 Hz tick on the monotonic clock (the node's
own boot time). Received frames go straight from the transport callback to the codec and the core.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from aerocommon.transport import SerialTransport, Transport, open_transport
from gripper_node.mcu import McuLink
from gripper_node.node import GripperNode, NodeConfig
from gripper_node.virtual import VirtualGripper, VirtualPayload
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

__all__ = ["NodeRun", "SerialBackend", "VirtualBackend", "run_node"]

log = logging.getLogger(__name__)
_TICK_S = 1.0 / contract.STATUS_HZ


@dataclass(frozen=True, slots=True)
class SerialBackend:
    device: str
    baud: int = 115200


@dataclass(frozen=True, slots=True)
class VirtualBackend:
    payload: VirtualPayload
    membrane_offset_m: float = 0.109
    noise_n: float = 0.02
    seed: int = 0
    xy_tolerance_m: float = 0.10


class NodeRun:
    """One running node: its transports, codec and core (tests reach in through these)."""

    def __init__(self, link: Transport, node: GripperNode, codec: MavCodec, clock: Callable[[], float],
                 mcu: tuple[McuLink, Transport] | None, virtual: VirtualGripper | None) -> None:
        self.link, self.node, self.codec, self.clock = link, node, codec, clock
        self.mcu, self.virtual = mcu, virtual
        link.receive_with(self._on_bytes)
        if mcu is not None:
            mcu[1].receive_with(lambda data: mcu[0].feed(data, clock()))

    def _on_bytes(self, data: bytes) -> None:
        t = self.clock()
        for msg in self.codec.feed(data):
            if (self.virtual is not None and isinstance(msg, mav.MAVLink_local_position_ned_message)
                    and msg.get_srcSystem() == self.node.system_id and msg.get_srcComponent() == 1):
                self.virtual.observe_local_position_ned(msg.x, msg.y, msg.z)
            self._send(self.node.handle(msg, t))

    def _send(self, msgs: list[MAVLinkMessage]) -> None:
        if msgs and self.node.system_id is not None:
            self.codec.mav.srcSystem = self.node.system_id
        for m in msgs:
            self.link.send(self.codec.encode(m))

    def tick(self) -> None:
        t = self.clock()
        self._send(self.node.tick(t))
        if self.mcu is not None:
            out = self.mcu[0].take_output(t)
            if out:
                self.mcu[1].send(out)

    async def run(self, stop: asyncio.Event) -> None:
        """Tick at 100 Hz until ``stop`` is set or the network link closes."""
        next_t = time.monotonic()
        while not stop.is_set() and not self.link.closed:
            self.tick()
            next_t += _TICK_S
            delay = next_t - time.monotonic()
            if delay < -0.1:                                # fell behind (a stalled machine): no burst
                next_t = time.monotonic()
            await asyncio.sleep(max(delay, 0.0))

    async def aclose(self) -> None:
        await self.link.aclose()
        if self.mcu is not None:
            await self.mcu[1].aclose()


async def open_node(connect: str, backend: SerialBackend | VirtualBackend,
                    config: NodeConfig | None = None) -> NodeRun:
    """Open the transports and build the node (raises LinkUrlError / TransportError)."""
    cfg = config if config is not None else NodeConfig()
    t0 = time.monotonic()

    def clock() -> float:
        return time.monotonic() - t0

    mcu: tuple[McuLink, Transport] | None = None
    virtual: VirtualGripper | None = None
    if isinstance(backend, SerialBackend):
        port = await SerialTransport.open(backend.device, backend.baud)
        link_to_mcu = McuLink()
        mcu = (link_to_mcu, port)
        node = GripperNode(link_to_mcu, cfg)
    else:
        virtual = VirtualGripper(backend.payload, membrane_offset_m=backend.membrane_offset_m,
                                 noise_n=backend.noise_n, seed=backend.seed,
                                 xy_tolerance_m=backend.xy_tolerance_m)
        node = GripperNode(virtual, cfg)
    try:
        link = await open_transport(connect)
    except Exception:
        if mcu is not None:
            await mcu[1].aclose()
        raise
    codec = MavCodec(cfg.system_id or 1, cfg.component_id)
    return NodeRun(link, node, codec, clock, mcu, virtual)


async def run_node(connect: str, backend: SerialBackend | VirtualBackend, config: NodeConfig | None = None,
                   stop: asyncio.Event | None = None) -> None:
    """Run the node until ``stop`` (or the link closes)."""
    run = await open_node(connect, backend, config)
    try:
        await run.run(stop if stop is not None else asyncio.Event())
    finally:
        await run.aclose()
