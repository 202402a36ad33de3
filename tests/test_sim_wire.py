"""A wire with a size (issue 24): SerialWire's budget sans-IO, then a 57600-baud radio link on real sockets
(lockstep, real Simulation) carrying at most its capacity both ways, with RADIO_STATUS."""

from __future__ import annotations

import pytest
from test_sim_mavlink import lockstep_sim, run

from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import SimConfig
from hil_sim.server.wire import SerialWire
from mavlink_dialect import jamming_gripper as mav

_POS_MASK = 0b0000_1111_1111_1000  # position only


class TestSerialWire:
    def test_that_a_frame_leaves_after_its_serialisation_time_behind_the_queue(self) -> None:
        w: SerialWire[str] = SerialWire(5760.0, 2048)
        assert w.push(0.0, "a", 576) and w.push(0.0, "b", 576)
        assert w.pop(0.099) == [] and w.pop(0.1) == ["a"]  # 576 B at 5760 B/s: 0.1 s
        assert w.pop(0.15) == [] and w.pop(0.2) == ["b"]  # queued behind a

    def test_that_a_full_buffer_drops_whole_frames_like_a_sik_radio(self) -> None:
        w: SerialWire[int] = SerialWire(5760.0, 1000)
        kept = [w.push(0.0, i, 300) for i in range(5)]
        assert kept == [True, True, True, False, False]
        assert w.stats.dropped_frames == 2 and w.stats.dropped_bytes == 600
        assert w.push(0.06, 9, 300)  # 0.06 s later one frame (300 B = 52 ms) has left: room again

    def test_that_a_flood_is_carried_at_the_capacity(self) -> None:
        w: SerialWire[int] = SerialWire(5760.0, 2048)
        got = 0
        for i in range(1000):  # 10 s of 63-byte frames at 100 Hz: 6300 B/s offered
            w.push(i * 0.01, i, 63)
            got += 63 * len(w.pop(i * 0.01))
        assert got / 10.0 == pytest.approx(5760.0, rel=0.05)
        assert w.stats.dropped_frames > 0


def _radio() -> SimConfig:
    return SimConfig(realism=RealismConfig.model_validate({"preset": "px4", "link": {"kind": "radio"}}),
                     payload={"enabled": False})  # type: ignore[arg-type]


async def test_that_a_57600_baud_radio_carries_at_most_its_capacity_both_ways() -> None:
    cfg = _radio()
    capacity = cfg.realism.link.capacity_b_s
    assert capacity == 5760.0

    def setpoint(q) -> mav.MAVLink_set_position_target_local_ned_message:  # noqa: ANN001 - the test peer
        return q.mav.set_position_target_local_ned_encode(1, 1, 1, mav.MAV_FRAME_LOCAL_NED, _POS_MASK,
                                                          0.1, 0.2, -1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.3, 0.1)

    def flood(q) -> None:  # noqa: ANN001 - the test peer
        for _ in range(5):  # 5 setpoints per 50 ms tick: 100 Hz, 6.3 kB/s, like the GCS's offboard stream
            q.send(setpoint(q))
        q.send(q.mav.param_request_list_encode(1, 1))  # ~1 kB of PARAM_VALUEs downlink per tick

    async with lockstep_sim(cfg) as (srv, p):
        up = srv.links[0].wire_up
        assert up is not None
        await run(p.step, 1.0, flood)  # queues fill
        handled0, bytes0, frames0 = srv.autopilot.stats.handled, up.stats.delivered_bytes, up.stats.delivered_frames  # type: ignore[union-attr]
        msgs = await run(p.step, 5.0, flood)
        handled = srv.autopilot.stats.handled - handled0  # type: ignore[union-attr]
        up_bytes = up.stats.delivered_bytes - bytes0
        down_bytes = sum(len(m.get_msgbuf()) for m in msgs if m.get_type() != "UG_SIM_LOCKSTEP")
    assert handled == up.stats.delivered_frames - frames0  # what crossed the wire reached the autopilot
    assert up_bytes / 5.0 <= 1.1 * capacity and up_bytes / 5.0 > 0.7 * capacity
    assert down_bytes / 5.0 <= 1.1 * capacity and down_bytes / 5.0 > 0.7 * capacity
    assert up.stats.dropped_frames > 0  # what did not fit the buffer was dropped
    radio = [m for m in msgs if m.get_type() == "RADIO_STATUS"]
    assert 4 <= len(radio) <= 6 and all(m.get_srcSystem() == 51 for m in radio)
    assert min(m.txbuf for m in radio) < 50  # the radio's buffer is filling


async def test_that_frames_waiting_on_the_wire_are_not_counted_lost_behind_the_lockstep_echo() -> None:
    from gcs.link.sequence import SequenceGaps  # the GCS's own loss counter reads the frames

    async with lockstep_sim(_radio()) as (srv, p):
        msgs = await run(p.step, 5.0)
        down = srv.links[0].wire_down
        assert down is not None and down.stats.dropped_frames == 0  # streams fit: nothing was dropped
    seq = SequenceGaps()
    for m in msgs:
        seq.update(m.get_srcSystem(), m.get_srcComponent(), m.get_seq())
    assert seq.lost.get(1, 0) == 0  # 193 of 395 before the echo repeated the last delivered number
