"""Peer heartbeat tracking: loss within the configured timeout, recovery reported."""

from __future__ import annotations

import asyncio

import pytest

from gcs.link import (
    HeartbeatMonitor,
    HeartbeatSchedule,
    LinkLost,
    LinkRecovered,
    MavConnection,
    PeerConnected,
    UdpTransport,
    open_transport,
)
from gcs.link.testing import FakeClock, MemoryLink


class TestHeartbeatMonitor:
    def test_that_there_is_no_timer_before_the_first_heartbeat(self) -> None:
        mon = HeartbeatMonitor(timeout_s=3.0)
        assert mon.get_timer() is None
        assert mon.handle_timer(100.0) == []
        assert not mon.connected

    def test_that_the_first_heartbeat_connects_and_arms_the_loss_timer(self) -> None:
        mon = HeartbeatMonitor(timeout_s=3.0)
        assert mon.on_heartbeat(10.0, 1, 1) == [PeerConnected(10.0, 1, 1)]
        assert mon.get_timer() == 13.0
        assert mon.connected

    def test_that_loss_is_reported_once_exactly_at_the_timeout_and_recovery_on_the_next(self) -> None:
        clock = FakeClock(0.0)
        mon = HeartbeatMonitor(timeout_s=2.5)
        mon.on_heartbeat(clock())
        clock.advance(2.4)
        assert mon.handle_timer(clock()) == []
        now = mon.get_timer()
        assert now == pytest.approx(2.5)
        clock.set(now)
        assert mon.handle_timer(clock()) == [LinkLost(2.5, 0.0, 2.5)]
        assert mon.get_timer() is None and mon.lost and not mon.connected
        clock.advance(10.0)
        assert mon.handle_timer(clock()) == []
        assert mon.on_heartbeat(clock()) == [LinkRecovered(12.5, 12.5)]
        assert mon.connected and mon.get_timer() == pytest.approx(15.0)
        assert mon.loss_count == 1

    def test_that_steady_1hz_heartbeats_never_lose_the_link(self) -> None:
        mon = HeartbeatMonitor(timeout_s=3.0)
        events = []
        for k in range(200):
            t = k * 1.0
            timer = mon.get_timer()
            if timer is not None and timer <= t:
                events += mon.handle_timer(timer)
            events += mon.on_heartbeat(t)
        assert events == [PeerConnected(0.0, 0, 0)]

    def test_that_each_gap_longer_than_the_timeout_is_one_loss(self) -> None:
        mon = HeartbeatMonitor(timeout_s=1.0)
        arrivals = [0.0, 0.5, 1.2, 3.0, 3.5, 6.0, 6.9]
        events = []
        for t in arrivals:
            timer = mon.get_timer()
            if timer is not None and timer <= t:
                events += mon.handle_timer(timer)
            events += mon.on_heartbeat(t)
        lost = [e for e in events if isinstance(e, LinkLost)]
        recovered = [e for e in events if isinstance(e, LinkRecovered)]
        assert [e.t_s for e in lost] == pytest.approx([2.2, 4.5])
        assert [e.t_s for e in recovered] == pytest.approx([3.0, 6.0])
        assert [e.outage_s for e in recovered] == pytest.approx([1.8, 2.5])

    def test_that_a_non_positive_timeout_is_refused(self) -> None:
        with pytest.raises(ValueError, match="timeout_s"):
            HeartbeatMonitor(0.0)


class TestHeartbeatSchedule:
    def test_that_heartbeats_are_due_at_start_then_every_period_without_bursts(self) -> None:
        sched = HeartbeatSchedule(rate_hz=1.0)
        assert sched.due(0.0) and sched.get_timer() == 1.0
        assert not sched.due(0.5)
        assert sched.due(1.0) and sched.get_timer() == 2.0
        assert sched.due(7.3) and sched.get_timer() == pytest.approx(8.3)  # after a stall: no catch-up burst
        assert not sched.due(7.4)


class TestConnectionHeartbeats:
    async def test_that_a_gcs_sends_1hz_gcs_heartbeats_with_its_ids(self) -> None:
        a, b = MemoryLink.pair()
        async with MavConnection(a, system_id=255, component_id=191) as onboard, \
                MavConnection(b, system_id=1, component_id=1, heartbeat_rate_hz=None) as peer:
            hb = await peer.wait_heartbeat(timeout_s=3)
            assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.type, hb.autopilot) == (255, 191, 6, 8)
            assert onboard.stats.heartbeats_sent == 1

    async def test_that_own_system_heartbeats_do_not_count_as_the_peer(self) -> None:
        a, b = MemoryLink.pair()
        async with MavConnection(a, system_id=255, heartbeat_rate_hz=20, peer_timeout_s=None), \
                MavConnection(b, system_id=255, component_id=1, heartbeat_rate_hz=None) as me:
            await asyncio.sleep(0.2)
            assert me.stats.peer_heartbeats == 0 and me.stats.rx_messages > 0 and not me.link_up

    async def test_that_loss_and_recovery_are_reported_over_real_udp(self) -> None:
        timeout_s = 0.4
        gcs_t = await open_transport("udpin:127.0.0.1:0")
        sim_t = await UdpTransport.open(local=("127.0.0.1", 0), remote=gcs_t.local_address)
        async with MavConnection(sim_t, system_id=1, component_id=1, heartbeat_rate_hz=20) as sim, \
                MavConnection(gcs_t, peer_timeout_s=timeout_s, heartbeat_rate_hz=None) as gcs:
            seen = []
            gcs.add_event_listener(seen.append)
            events = gcs.events()
            assert isinstance(await asyncio.wait_for(anext(events), 5), PeerConnected)
            assert gcs.link_up
            real_send = sim_t.send
            sim_t.send = lambda data: None  # the radio goes quiet
            lost = await asyncio.wait_for(anext(events), 5)
            assert isinstance(lost, LinkLost) and not gcs.link_up
            assert lost.t_s - lost.last_heartbeat_t_s >= timeout_s
            sim_t.send = real_send
            recovered = await asyncio.wait_for(anext(events), 5)
            assert isinstance(recovered, LinkRecovered) and gcs.link_up
            assert recovered.outage_s >= timeout_s
            assert gcs.stats.link_losses == 1
            assert [type(e) for e in seen] == [PeerConnected, LinkLost, LinkRecovered]
            assert sim.stats.heartbeats_sent > 0
