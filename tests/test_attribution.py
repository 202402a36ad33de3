"""Who changed the mode, from evidence: foreign command/ack, RC movement, link gap, STATUSTEXT, system_status."""

from __future__ import annotations

from gcs.planner.attribution import SET_MODE_MESSAGE, TakeoverEvidence
from mavlink_dialect.codec import dialect

OWN = (245, 190)


def _flying(ev: TakeoverEvidence, until_s: float, *, setpoints: bool = True, rx: bool = True) -> None:
    t = 0.0
    while t <= until_s + 1e-9:
        if setpoints:
            ev.setpoint_sent(t)
        if rx:
            ev.received(t)
            ev.rc_channels(t, [1500, 1500, 1000, 1500, 1000, 1000, 0, 65535])
        t += 0.05


def test_that_a_link_gap_longer_than_com_of_loss_t_is_the_offboard_loss_failsafe_with_its_gap() -> None:
    ev = TakeoverEvidence(*OWN, offboard_loss_s=1.0)
    _flying(ev, 10.0)
    ev.received(11.5)  # 1.5 s of silence both ways (a link drop), then the heartbeat in POSITION
    ev.statustext(11.5, "Failsafe: offboard control lost, switching to POSCTL")
    a = ev.attribute(11.5, "POSITION", manual_mode=True)
    assert (a.kind, a.cause) == ("autopilot_failsafe", "offboard_loss")
    assert "for 1.5 s > COM_OF_LOSS_T 1 s" in a.reason and "offboard-loss failsafe switched to POSITION" in a.reason
    assert "Failsafe: offboard control lost" in a.reason


def test_that_our_own_setpoint_gap_counts_too() -> None:
    ev = TakeoverEvidence(*OWN, offboard_loss_s=1.0)
    _flying(ev, 5.0)
    for i in range(40):  # telemetry keeps coming; our setpoints stall 1.4 s (a GCS hiccup)
        ev.received(5.0 + i * 0.05)
    ev.setpoint_sent(6.4)
    a = ev.attribute(6.5, "POSITION", manual_mode=True)
    assert a.cause == "offboard_loss" and "no setpoint left the GCS for 1.4 s" in a.reason


def test_that_a_second_ground_stations_command_or_its_ack_is_a_ground_station_takeover() -> None:
    ev = TakeoverEvidence(*OWN)
    _flying(ev, 5.0)
    ev.ack_seen(5.0, dialect.MAV_CMD_DO_SET_MODE, dialect.MAV_RESULT_ACCEPTED, (255, 190))
    a = ev.attribute(5.1, "HOLD", manual_mode=False)
    assert (a.kind, a.cause) == ("ground_station_takeover", "foreign_command")
    assert "accepted MAV_CMD_DO_SET_MODE from system 255 component 190" in a.reason
    ev2 = TakeoverEvidence(*OWN)
    _flying(ev2, 5.0)
    ev2.command_seen(5.0, (255, 190), SET_MODE_MESSAGE)
    assert ev2.attribute(5.1, "RTL", manual_mode=False).kind == "ground_station_takeover"


def test_that_our_own_acks_and_rejected_foreign_commands_are_not_evidence() -> None:
    ev = TakeoverEvidence(*OWN)
    _flying(ev, 5.0)
    ev.ack_seen(5.0, dialect.MAV_CMD_DO_SET_MODE, dialect.MAV_RESULT_ACCEPTED, OWN)
    ev.ack_seen(5.0, dialect.MAV_CMD_DO_SET_MODE, dialect.MAV_RESULT_DENIED, (255, 190))
    ev.ack_seen(5.0, dialect.MAV_CMD_REQUEST_MESSAGE, dialect.MAV_RESULT_ACCEPTED, (255, 190))
    ev.command_seen(5.0, OWN, dialect.MAV_CMD_DO_SET_MODE)
    a = ev.attribute(5.1, "HOLD", manual_mode=False)
    assert (a.kind, a.cause) == ("autopilot_failsafe", "mode_only") and "no foreign command" in a.reason


def test_that_rc_channels_moving_is_the_pilot() -> None:
    ev = TakeoverEvidence(*OWN)
    _flying(ev, 5.0)
    ev.rc_channels(5.02, [1500, 1500, 1000, 1500, 1000, 1010, 0, 65535])  # noise: not a move
    ev.rc_channels(5.05, [1500, 1500, 1000, 1500, 1800, 1000, 0, 65535])  # the mode switch
    a = ev.attribute(5.1, "POSITION", manual_mode=True)
    assert (a.kind, a.cause) == ("pilot_takeover", "rc_input") and "RC channel 5 moved 1000 -> 1800 us" in a.reason


def test_that_statustext_and_system_status_name_a_failsafe_and_old_evidence_expires() -> None:
    ev = TakeoverEvidence(*OWN, window_s=3.0)
    _flying(ev, 20.0)
    ev.statustext(20.0, "Failsafe: critical battery")
    a = ev.attribute(20.1, "RTL", manual_mode=False)
    assert a.cause == "failsafe_report" and "critical battery" in a.reason
    for i in range(200):
        ev.received(20.05 + i * 0.05)
        ev.setpoint_sent(20.05 + i * 0.05)
    assert ev.attribute(30.0, "RTL", manual_mode=False).cause == "mode_only"  # 10 s later: expired
    ev.heartbeat(30.0, dialect.MAV_STATE_CRITICAL)
    assert "system_status CRITICAL" in ev.attribute(30.1, "LAND", manual_mode=False).reason


def test_that_with_no_evidence_the_mode_decides_and_says_so() -> None:
    ev = TakeoverEvidence(*OWN)
    _flying(ev, 5.0)
    a = ev.attribute(5.1, "POSITION", manual_mode=True)
    assert (a.kind, a.cause) == ("pilot_takeover", "mode_only") and "a pilot's mode" in a.reason
