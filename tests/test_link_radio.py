"""Issue 24: a telemetry radio's RADIO_STATUS (sans-IO watcher), our uplink meter, preflight and the FSM."""

from __future__ import annotations

import asyncio

import pytest

from gcs.flight.preflight import check_radio
from gcs.link.connection import MavConnection
from gcs.link.radio import RadioLimits, RadioWatch, setpoint_frame_bytes
from gcs.link.testing import MemoryLink
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.fsm import MissionFsm, Phase
from mavlink_dialect.codec import MavCodec, MAVLinkMessage

SIK = MavCodec(51, 68)  # a SiK radio's identity (it never signs)
BUSY_B_S = 6500  # the GCS's 100 Hz setpoints over a radio


def _status(rxerrors: int, txbuf: int = 100, codec: MavCodec = SIK) -> MAVLinkMessage:
    """A RADIO_STATUS as it arrives: encoded by the radio, decoded by us."""
    rx = MavCodec(245, 190)
    (msg,) = rx.feed(codec.encode(codec.mav.radio_status_encode(200, 190, txbuf, 40, 45, rxerrors, 3)))
    return msg


def _feed(watch: RadioWatch, errors: list[int], *, uplink_b_s: float = BUSY_B_S, txbuf: int = 100,
          t0_s: float = 10.0) -> list[str | None]:
    """One report a second; the verdict after each."""
    return [watch.handle(_status(e, txbuf), t0_s + k, int(uplink_b_s * k)) for k, e in enumerate(errors)]


class TestRadioWatch:
    def test_that_a_marginal_overload_is_saturation_too(self) -> None:
        w = RadioWatch()  # the real-time garage: ~5.9 kB/s into a 5.76 kB/s wire, a few overruns a second
        verdicts = _feed(w, [0, 1, 6, 10, 14], uplink_b_s=5900)
        assert verdicts[:2] == [None, None] and verdicts[2] is not None
        assert "rxerrors +6 in 2.0 s (3/s)" in verdicts[2] and "sends 5.9 kB/s" in verdicts[2]

    def test_that_steadily_growing_rxerrors_under_our_load_is_a_saturated_link(self) -> None:
        w = RadioWatch()
        verdicts = _feed(w, [0, 17, 34, 51, 68])  # the simulator's 57600-baud radio under 100 Hz setpoints
        assert verdicts[:2] == [None, None]  # one interval is no evidence: two at least, over 60 % of the window
        reason = verdicts[2]
        assert reason is not None and verdicts[3] == verdicts[4] == reason  # latched: the first reason stays
        assert reason.startswith("radio link saturated: RADIO_STATUS from system 51 component 68")
        assert "rxerrors +34 in 2.0 s (17/s)" in reason and "txbuf 100 % free" in reason
        assert "the GCS sends 6.5 kB/s" in reason and "57600-baud SiK radio" in reason
        assert w.uplink_b_s() == pytest.approx(BUSY_B_S, rel=1e-3)
        assert w.latest is not None and w.latest.rxerrors == 68 and w.latest.remrssi == 190

    def test_that_a_quiet_radio_is_not_saturated(self) -> None:
        w = RadioWatch()
        assert _feed(w, [7] * 30) == [None] * 30  # old errors, none new: fine however long
        assert w.evidence() is None and w.seen

    def test_that_a_single_overrun_is_not_saturation(self) -> None:
        w = RadioWatch()
        assert _feed(w, [0, 0, 60, 60, 60, 60, 61, 61, 61]) == [None] * 9  # one burst, then one more error
        assert w.evidence() is None

    def test_that_slow_error_growth_below_the_rate_is_not_saturation(self) -> None:
        w = RadioWatch()
        assert all(v is None for v in _feed(w, [k for k in range(20)]))  # 1/s < 2/s: a noisy, working link

    def test_that_errors_without_our_load_are_evidence_but_not_our_saturation(self) -> None:
        w = RadioWatch()
        assert _feed(w, [0, 10, 20, 30], uplink_b_s=300) == [None] * 4  # the vehicle's downlink, or noise
        evidence = w.evidence()
        assert evidence is not None and "rxerrors +30 in 3.0 s" in evidence and "sends 0.3 kB/s" in evidence

    def test_that_a_full_radio_buffer_under_our_load_is_saturated(self) -> None:
        w = RadioWatch()
        verdicts = _feed(w, [0, 0, 0, 0], txbuf=8)  # SiK: txbuf, the serial buffer of what we send, ~empty
        assert verdicts[-1] is not None and "txbuf 8 % free" in verdicts[-1] and "rxerrors" not in verdicts[-1]
        w2 = RadioWatch()
        assert _feed(w2, [0, 0, 0, 0], txbuf=35) == [None] * 4  # low-ish (SiK flow control) but not full

    def test_that_a_radio_restart_counts_from_zero(self) -> None:
        w = RadioWatch()
        assert _feed(w, [40000, 40000, 2, 2, 2, 2]) == [None] * 6  # a reboot: 2 new errors, never -39998
        assert w.evidence() is None

    def test_that_each_radio_is_judged_on_its_own_reports(self) -> None:
        w = RadioWatch()
        px4 = MavCodec(1, 1)  # PX4 relays its own radio's status as the autopilot
        for k in range(5):
            w.handle(_status(0), 10.0 + k, BUSY_B_S * k)
            w.handle(_status(20 * k, codec=px4), 10.5 + k, BUSY_B_S * k)
        assert w.verdict is not None and "from system 1 component 1" in w.verdict

    def test_that_sparse_reports_need_the_window(self) -> None:
        w = RadioWatch(RadioLimits(window_s=3.0))
        assert [w.handle(_status(e), t, int(BUSY_B_S * t)) for t, e in ((0.0, 0), (0.5, 30), (1.0, 60))] \
            == [None] * 3  # 1 s of evidence is not the 3 s window (60 % of it at least)

    def test_that_other_messages_are_ignored(self) -> None:
        w = RadioWatch()
        hb = MavCodec(1, 1)
        (msg,) = MavCodec(245, 190).feed(hb.encode(hb.mav.heartbeat_encode(2, 12, 0, 0, 3)))
        assert w.handle(msg, 1.0, 0) is None and not w.seen


async def test_that_the_uplink_meter_counts_what_we_send_but_the_lockstep_grants() -> None:
    a, b = MemoryLink.pair()
    conn = MavConnection(a, heartbeat_rate_hz=None, peer_timeout_s=None)
    hb = conn.send(conn.mav.heartbeat_encode(6, 8, 0, 0, 4))
    conn.send(conn.mav.ug_sim_lockstep_encode(1, 1, 1_000_000, 0))  # the simulator's clock, off its wire
    assert conn.outbox.link_bytes == len(hb)
    conn.hold_sends()
    sp = conn.send(conn.mav.set_attitude_target_encode(1, 1, 1, 0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.5))
    conn.release_sends()  # held frames count when sent, as the others
    assert conn.outbox.link_bytes == len(hb) + len(sp)
    await asyncio.sleep(0)
    await conn.aclose()
    await b.aclose()


async def test_that_an_unsigned_radio_status_reaches_the_watch_on_a_signed_link() -> None:
    a, b = MemoryLink.pair()
    conn = MavConnection(a, signing_key=bytes(range(32)), require_signed=True, heartbeat_rate_hz=None,
                         peer_timeout_s=None)
    watch = RadioWatch()
    conn.add_listener(lambda m: watch.handle(m, conn.now(), conn.outbox.link_bytes), ("RADIO_STATUS",))
    forger = MavCodec(1, 1)  # unsigned, not on the whitelist: dropped
    conn.feed(forger.encode(forger.mav.heartbeat_encode(2, 12, 0, 0, 3)))
    conn.feed(SIK.encode(SIK.mav.radio_status_encode(180, 170, 90, 30, 35, 4, 1)))  # issue 23's whitelist
    assert watch.latest is not None and (watch.latest.rssi, watch.latest.txbuf_pct) == (180, 90)
    assert conn.stats.unsigned_rejected == 1
    await conn.aclose()
    await b.aclose()


def test_that_the_setpoint_frame_size_is_what_goes_on_the_wire() -> None:
    assert setpoint_frame_bytes(signed=False) == 65  # SET_POSITION_TARGET_LOCAL_NED: 53 B payload + 12
    assert setpoint_frame_bytes(signed=True) == 65 + 13


class TestPreflight:
    def test_that_no_radio_says_nothing(self) -> None:
        assert check_radio(RadioWatch(), 6500.0) == ([], [])

    def test_that_a_radio_is_printed_with_what_the_flight_will_send(self) -> None:
        w = RadioWatch()
        _feed(w, [0, 0, 0], uplink_b_s=200)
        problems, lines = check_radio(w, 6500.0)
        assert problems == []
        assert lines[0].startswith("telemetry radio (system 51 component 68): RSSI 200 (remote 190), noise 40 "
                                   "(remote 45), txbuf 100 % free, rxerrors 0")
        assert "~6.5 kB/s of setpoints" in lines[0] and "57600-baud SiK radio" in lines[1]
        assert check_radio(w, 2000.0)[1][1:] == []  # a rate a slow radio carries: no warning

    def test_that_overruns_before_take_off_refuse_naming_the_radio(self) -> None:
        w = RadioWatch()
        _feed(w, [0, 12, 25, 40], uplink_b_s=300)
        problems, _ = check_radio(w, 6500.0)
        assert len(problems) == 1 and problems[0].startswith("radio link saturated: RADIO_STATUS from system 51")
        assert problems[0].endswith("(before take-off)")


class TestFsm:
    @pytest.mark.parametrize("phase_events", [1, 3, 6])  # takeoff, approach, descend
    def test_that_a_saturated_link_lands_with_its_reason_as_link_lost(self, phase_events: int) -> None:
        fsm = MissionFsm("m")
        for e in (ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.TargetLocked(9.0, (1.0, 2.0, 0.1)),
                  ev.FunnelEntered(20.0))[:phase_events]:
            fsm.handle(e)
        assert fsm.handle(ev.LinkSaturated(30.0, "radio link saturated: numbers")) is Phase.ABORT_LAND
        assert (fsm.abort_kind, fsm.abort_reason) == (AbortKind.LINK_LOST, "radio link saturated: numbers")
        assert fsm.handle(ev.LinkSaturated(31.0, "again")) is Phase.ABORT_LAND  # the first reason stays
        assert fsm.abort_reason == "radio link saturated: numbers"
        assert fsm.handle(ev.Landed(40.0, 0.2)) is Phase.ABORTED

    def test_that_a_saturated_link_in_preflight_ends_there(self) -> None:
        fsm = MissionFsm("m")
        assert fsm.handle(ev.LinkSaturated(1.0, "radio link saturated: numbers")) is Phase.ABORTED
        assert fsm.abort_kind is AbortKind.LINK_LOST
