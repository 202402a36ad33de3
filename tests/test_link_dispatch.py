"""Who hears a received message (gcs.link.dispatch) and how sends are held (gcs.link.outbox).

Driven through `MavConnection.feed` on an in-memory link, as the reader task drives it.
"""

from __future__ import annotations

import asyncio

import pytest

from gcs.link import LinkClosed, LinkTimeout, MavConnection, Subscription
from gcs.link.testing import MemoryLink
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

_PEER = MavCodec(1, 1)


def _status(t_us: int) -> bytes:
    return _PEER.encode(_PEER.mav.ug_gripper_status_encode(t_us, -1.0, 0.5, 0.0, 0, 0, 0))


def _heartbeat() -> bytes:
    return _PEER.encode(_PEER.mav.heartbeat_encode(2, 12, 0, 0, 3))


def _connection() -> tuple[MavConnection, MemoryLink]:
    ours, theirs = MemoryLink.pair()
    return MavConnection(ours, heartbeat_rate_hz=None, peer_timeout_s=None), theirs


class TestSubscriptions:
    async def test_that_a_full_subscription_keeps_the_newest_and_the_link_counts_the_drops(self) -> None:
        conn, _ = _connection()
        sub = conn.subscribe("UG_GRIPPER_STATUS", maxsize=3)
        for t in range(5):
            conn.feed(_status(t))
        assert sub.overflow == 2 and conn.stats.queue_overflow == 2
        sub.close()  # the end mark takes the oldest one's place too; a closed subscription's drops still count
        assert conn.stats.queue_overflow == 3
        assert [m.time_usec async for m in sub] == [3, 4]  # type: ignore[attr-defined]
        conn.feed(_status(9))  # no longer delivered to it
        assert conn.stats.queue_overflow == 3 and sub.overflow == 3

    async def test_that_a_subscription_gets_only_its_types(self) -> None:
        conn, _ = _connection()
        with conn.subscribe(["HEARTBEAT"]) as beats, conn.subscribe() as everything:
            conn.feed(_status(1) + _heartbeat())
        assert [m.get_type() async for m in beats] == ["HEARTBEAT"]
        assert [m.get_type() async for m in everything] == ["UG_GRIPPER_STATUS", "HEARTBEAT"]

    async def test_that_a_subscription_tells_its_owner_when_it_closes(self) -> None:
        closed: list[Subscription] = []
        sub = Subscription(None, 4, on_close=closed.append)
        sub.close()
        sub.close()  # once only
        assert closed == [sub]
        assert [m async for m in sub] == []

    async def test_that_closing_the_connection_ends_subscriptions_and_wakes_waiters(self) -> None:
        conn, _ = _connection()
        sub = conn.subscribe("HEARTBEAT")
        waiter = asyncio.create_task(conn.wait_for("HEARTBEAT", timeout_s=5.0))
        await asyncio.sleep(0)
        await conn.aclose()
        with pytest.raises(LinkClosed):
            await waiter
        assert [m async for m in sub] == []
        assert [m async for m in conn.subscribe("HEARTBEAT")] == []  # subscribing after the close: ended
        assert [ev async for ev in conn.events()] == []


class TestDispatchOrder:
    async def test_that_waiters_then_listeners_then_subscriptions_hear_a_message(self) -> None:
        conn, _ = _connection()
        heard: list[str] = []
        sub = conn.subscribe("HEARTBEAT")

        def waiter_predicate(m: MAVLinkMessage) -> bool:
            heard.append("waiter")
            return True

        def listener(m: MAVLinkMessage) -> None:
            heard.append(f"listener, queued {sub.pending}")

        conn.add_listener(listener, "HEARTBEAT")
        waiting = asyncio.create_task(conn.wait_for("HEARTBEAT", waiter_predicate, timeout_s=1.0))
        await asyncio.sleep(0)
        conn.feed(_heartbeat())
        assert (await waiting).get_type() == "HEARTBEAT"
        assert heard == ["waiter", "listener, queued 0"]
        sub.close()
        assert [m.get_type() async for m in sub] == ["HEARTBEAT"]

    async def test_that_a_failing_listener_stays_and_a_failing_predicate_fails_its_waiter_only(self) -> None:
        conn, _ = _connection()
        calls: list[int] = []

        def bad_listener(m: MAVLinkMessage) -> None:
            calls.append(1)
            raise RuntimeError("listener bug")

        def bad_predicate(m: MAVLinkMessage) -> bool:
            raise RuntimeError("predicate bug")

        remove = conn.add_listener(bad_listener)
        bad = asyncio.create_task(conn.wait_for("HEARTBEAT", bad_predicate, timeout_s=1.0))
        good = asyncio.create_task(conn.wait_for("HEARTBEAT", timeout_s=1.0))
        await asyncio.sleep(0)
        conn.feed(_heartbeat() + _heartbeat())
        with pytest.raises(RuntimeError, match="predicate bug"):
            await bad
        assert (await good).get_type() == "HEARTBEAT" and calls == [1, 1]
        remove()
        conn.feed(_heartbeat())
        assert calls == [1, 1]
        with pytest.raises(LinkTimeout):
            await conn.wait_for("HEARTBEAT", timeout_s=0.01)


class TestHeldSends:
    async def test_that_held_frames_go_out_together_in_order_on_release(self) -> None:
        conn, theirs = _connection()
        ours = conn.transport
        assert isinstance(ours, MemoryLink)
        conn.hold_sends()
        frames = [conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4)) for _ in range(3)]
        assert ours.sent == []
        conn.release_sends()
        assert ours.sent == [b"".join(frames)]  # one write of whole frames
        conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))
        assert len(ours.sent) == 2  # not held any more
        await conn.aclose()
        with pytest.raises(LinkClosed):
            conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))
        assert theirs.closed
