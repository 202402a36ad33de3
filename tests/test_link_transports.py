"""Two MavConnections exchanging dialect messages over real UDP, TCP and a pty pair."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

import pytest

from gcs.link import (
    LinkClosed,
    MavConnection,
    PtyTransport,
    TcpServerTransport,
    TcpTransport,
    Transport,
    TransportError,
    UdpTransport,
    open_transport,
)
from mavlink_dialect.codec import MavCodec, dialect


async def _udp_pair() -> tuple[Transport, Transport]:
    # Simulator side as PX4 SITL: bound, no peer until the GCS speaks (udpout GCS).
    sim = await UdpTransport.open(local=("127.0.0.1", 0))
    gcs = await open_transport(f"udpout:127.0.0.1:{sim.local_address[1]}")
    return sim, gcs


async def _udp_bind_and_send_pair() -> tuple[Transport, Transport]:
    # PX4 SITL shape: the sim binds one port and sends to the GCS's udpin port.
    gcs = await open_transport("udpin:127.0.0.1:0")
    sim = await UdpTransport.open(local=("127.0.0.1", 0), remote=gcs.local_address)
    return sim, gcs


async def _tcp_pair() -> tuple[Transport, Transport]:
    sim = await open_transport("tcpin:127.0.0.1:0")
    gcs = await open_transport(f"tcp:127.0.0.1:{sim.local_address[1]}")
    await asyncio.wait_for(sim.wait_for_client(), 5)
    return sim, gcs


async def _pty_pair() -> tuple[Transport, Transport]:
    sim = await PtyTransport.open()
    gcs = await open_transport(f"{sim.device}:921600")
    return sim, gcs


PAIRS = {"udp": _udp_pair, "udp-bind-send": _udp_bind_and_send_pair, "tcp": _tcp_pair, "pty": _pty_pair}


@contextlib.asynccontextmanager
async def connected(kind: str) -> AsyncIterator[tuple[MavConnection, MavConnection]]:
    sim_t, gcs_t = await PAIRS[kind]()
    async with MavConnection(sim_t, system_id=1, component_id=1, mav_type=dialect.MAV_TYPE_QUADROTOR,
                             autopilot=dialect.MAV_AUTOPILOT_PX4, heartbeat_rate_hz=20) as sim, \
            MavConnection(gcs_t, heartbeat_rate_hz=20) as gcs:
        yield sim, gcs


class TestTransports:
    @pytest.mark.parametrize("kind", list(PAIRS))
    async def test_that_two_endpoints_exchange_dialect_messages_both_ways(self, kind: str) -> None:
        async with connected(kind) as (sim, gcs):
            hb = await gcs.wait_heartbeat(timeout_s=5)
            assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.autopilot) == (1, 1, dialect.MAV_AUTOPILOT_PX4)
            gcs_hb = await sim.wait_heartbeat(timeout_s=5)
            assert (gcs_hb.get_srcSystem(), gcs_hb.get_srcComponent(), gcs_hb.type) == (245, 190, dialect.MAV_TYPE_GCS)  # MAVSDK's ids, not QGC's 255

            cmd_wait = asyncio.create_task(sim.wait_for("UG_GRIPPER_COMMAND", timeout_s=5))
            await asyncio.sleep(0)
            gcs.send(gcs.mav.ug_gripper_command_encode(1, 1, dialect.UG_GRIPPER_ACTION_CLOSE))
            cmd = await cmd_wait
            assert (cmd.target_system, cmd.action) == (1, dialect.UG_GRIPPER_ACTION_CLOSE)

            async with gcs.subscribe("UG_GRIPPER_STATUS") as statuses:
                for i in range(5):
                    sim.send(sim.mav.ug_gripper_status_encode(1000 * i, -1.5 * i, 1.0 - 0.2 * i, 0.2, 1, 1, 1))
                got = [await asyncio.wait_for(anext(statuses), 5) for _ in range(5)]
            assert [m.time_usec for m in got] == [0, 1000, 2000, 3000, 4000]
            assert got[3].force == pytest.approx(-4.5)
            assert gcs.stats.bad_frames == 0 and sim.stats.bad_frames == 0

    async def test_that_the_sender_owns_consecutive_sequence_numbers(self) -> None:
        async with connected("udp") as (sim, gcs):
            await gcs.wait_heartbeat(5)
            async with gcs.subscribe("UG_SIM_LOCKSTEP") as sub:
                for t in range(1, 11):
                    sim.send(sim.mav.ug_sim_lockstep_encode(255, 190, t, 0))
                got = [await asyncio.wait_for(anext(sub), 5) for _ in range(10)]
            seqs = [m.get_seq() for m in got]
            assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:], strict=False))

    async def test_that_a_stream_cut_into_single_bytes_is_reassembled(self) -> None:
        sim_t, gcs_t = await _tcp_pair()
        codec = MavCodec(1, 1)
        async with MavConnection(gcs_t, heartbeat_rate_hz=None) as gcs:
            frame = codec.encode(codec.mav.ug_gripper_status_encode(42, 2.5, 0.5, 0.0, 1, 0, 2))
            waiting = asyncio.create_task(gcs.wait_for("UG_GRIPPER_STATUS", timeout_s=5))
            await asyncio.sleep(0)
            for i in range(len(frame)):
                sim_t.send(frame[i:i + 1])
                await asyncio.sleep(0)
            assert (await waiting).time_usec == 42
        await sim_t.aclose()

    async def test_that_udpin_replies_to_the_peer_it_learned_from_the_first_datagram(self) -> None:
        listener = await open_transport("udpin:127.0.0.1:0")
        client = await UdpTransport.open(remote=listener.local_address)
        try:
            listener.send(b"nobody yet")
            assert listener.stats.tx_dropped == 1 and listener.peer is None
            client.send(b"hello")
            assert await asyncio.wait_for(listener.recv(), 5) == b"hello"
            assert listener.peer == ("127.0.0.1", client.local_address[1])
            listener.send(b"reply")
            assert await asyncio.wait_for(client.recv(), 5) == b"reply"
        finally:
            await listener.aclose()
            await client.aclose()

    async def test_that_a_peer_closing_tcp_closes_the_client_and_wakes_waiters(self) -> None:
        sim_t, gcs_t = await _tcp_pair()
        assert isinstance(gcs_t, TcpTransport) and isinstance(sim_t, TcpServerTransport)
        async with MavConnection(gcs_t, heartbeat_rate_hz=None) as gcs:
            waiting = asyncio.create_task(gcs.wait_for("HEARTBEAT", timeout_s=10))
            await asyncio.sleep(0.05)
            await sim_t.aclose()
            with pytest.raises(LinkClosed):
                await asyncio.wait_for(waiting, 5)
            with pytest.raises(LinkClosed):
                gcs.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))

    async def test_that_opening_a_missing_serial_device_is_a_transport_error(self, tmp_path) -> None:
        with pytest.raises(TransportError, match="no-such-tty"):
            await open_transport(f"{tmp_path}/no-such-tty:57600")

    async def test_that_connecting_to_a_closed_tcp_port_is_a_transport_error(self) -> None:
        server = await TcpServerTransport.listen("127.0.0.1", 0)
        port = server.local_address[1]
        await server.aclose()
        with pytest.raises(TransportError, match=str(port)):
            await open_transport(f"tcp:127.0.0.1:{port}", connect_timeout_s=2)


class TestReceiveWith:
    @pytest.mark.parametrize("kind", list(PAIRS))
    async def test_that_chunks_go_to_the_receiver_in_order_queued_ones_first_and_the_close_still_shows(
            self, kind: str) -> None:
        sim_t, gcs_t = await PAIRS[kind]()
        # the side that knows its peer sends (a bound udp side learns it from the first datagram)
        tx, rx = (sim_t, gcs_t) if kind == "udp-bind-send" else (gcs_t, sim_t)
        try:
            tx.send(b"first")  # waits in the receive queue until a receiver is set
            await asyncio.sleep(0.1)
            got: list[bytes] = []
            rx.receive_with(got.append)
            assert b"".join(got) == b"first"  # handed over from the queue at once
            for k in range(20):
                tx.send(b"chunk%02d" % k)
            for _ in range(100):
                if b"".join(got).endswith(b"chunk19"):
                    break
                await asyncio.sleep(0.01)
            assert b"".join(got) == b"first" + b"".join(b"chunk%02d" % k for k in range(20))
            await rx.aclose()
            with pytest.raises(LinkClosed):
                await asyncio.wait_for(rx.recv(), 2)
        finally:
            await sim_t.aclose()
            await gcs_t.aclose()

    async def test_that_a_failing_receiver_is_counted_and_the_transport_goes_on(self) -> None:
        sim_t, gcs_t = await _udp_pair()
        try:
            seen: list[bytes] = []

            def receiver(data: bytes) -> None:
                seen.append(data)
                if data == b"bad":
                    raise ValueError("consumer bug")

            sim_t.receive_with(receiver)
            for data in (b"ok", b"bad", b"after"):
                gcs_t.send(data)
            for _ in range(100):
                if len(seen) == 3:
                    break
                await asyncio.sleep(0.01)
            assert seen == [b"ok", b"bad", b"after"] and sim_t.stats.errors == 1
        finally:
            await sim_t.aclose()
            await gcs_t.aclose()
