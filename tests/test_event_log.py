"""The event log and its link watch: STATUSTEXT on the console and in events.jsonl, commands with acks and
the denial's reason, mode changes with who made them, foreign commands and acks."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

from aerocommon.px4 import Px4Mode
from gcs.flight.event_log import EVENT_LOG_NAME, EventLog, LinkWatch
from gcs.link import MavConnection
from gcs.link.testing import FakeClock, MemoryLink
from mavlink_dialect.codec import MavCodec, dialect


class _Rig:
    def __init__(self, tmp: Path) -> None:
        self.clock = FakeClock(10.0)
        self.conn = MavConnection(MemoryLink.pair()[0], heartbeat_rate_hz=None, peer_timeout_s=None)
        self.path = tmp / EVENT_LOG_NAME
        self.log = EventLog(self.path, self.clock)
        self.console = io.StringIO()
        self.watch = LinkWatch(self.conn, self.log, clock=self.clock, console=self.console).attach()
        self.vehicle, self.qgc = MavCodec(1, 1), MavCodec(255, 190)

    def vehicle_says(self, *msgs: Any) -> None:  # noqa: ANN401 - MAVLink messages
        for m in msgs:
            self.conn.feed(self.vehicle.encode(m))

    def heartbeat(self, mode: Px4Mode, status: int = dialect.MAV_STATE_ACTIVE) -> Any:  # noqa: ANN401
        return self.vehicle.mav.heartbeat_encode(2, 12, 1 | 128, mode.custom_mode, status)

    def events(self) -> list[dict[str, Any]]:
        self.watch.detach()
        self.log.close()
        return [json.loads(line) for line in self.path.read_text().splitlines()]


def test_that_a_denied_arm_has_its_statustext_on_the_console_and_in_the_event_log(tmp_path: Path) -> None:
    rig = _Rig(tmp_path)
    mav = rig.vehicle.mav
    rig.vehicle_says(mav.command_ack_encode(dialect.MAV_CMD_COMPONENT_ARM_DISARM, dialect.MAV_RESULT_TEMPORARILY_REJECTED,
                                            0, 0, 245, 190),
                     mav.statustext_encode(dialect.MAV_SEVERITY_CRITICAL, b"Arming denied: vehicle not landed", 0, 0))
    assert "autopilot: [CRITICAL] Arming denied: vehicle not landed" in rig.console.getvalue()
    assert rig.watch.denial_reason(9.0) == "Arming denied: vehicle not landed"
    events = rig.events()
    assert [e["kind"] for e in events] == ["statustext", "command"]
    assert events[1] | {"t_s": 0, "wall_s": 0} == {
        "t_s": 0, "wall_s": 0, "kind": "command", "command": "MAV_CMD_COMPONENT_ARM_DISARM",
        "result": "MAV_RESULT_TEMPORARILY_REJECTED", "reason": "Arming denied: vehicle not landed"}
    assert events[0]["severity"] == "CRITICAL" and events[0]["t_s"] == 10.0


async def test_that_mode_changes_say_who_made_them(tmp_path: Path) -> None:
    rig = _Rig(tmp_path)
    rig.vehicle_says(rig.heartbeat(Px4Mode.AUTO_LOITER))
    rig.conn.send(rig.conn.mav.command_long_encode(1, 1, dialect.MAV_CMD_DO_SET_MODE, 0, 1 | 128,
                                                    Px4Mode.OFFBOARD.main_mode, 0, 0, 0, 0, 0))
    rig.vehicle_says(rig.heartbeat(Px4Mode.OFFBOARD))
    # QGroundControl's Hold button: the vehicle's ack to system 255 is on the (broadcast) link
    rig.clock.advance(1.0)
    rig.vehicle_says(rig.vehicle.mav.command_ack_encode(dialect.MAV_CMD_DO_SET_MODE, dialect.MAV_RESULT_ACCEPTED,
                                                        0, 0, 255, 190), rig.heartbeat(Px4Mode.AUTO_LOITER))
    modes = [e for e in rig.events() if e["kind"] in ("mode", "foreign")]
    assert [(e["kind"], e.get("mode"), e.get("by")) for e in modes] == [
        ("mode", "AUTO_LOITER", None), ("mode", "OFFBOARD", "gcs"), ("foreign", None, None),
        ("mode", "AUTO_LOITER", "ground_station_takeover")]
    assert "accepted MAV_CMD_DO_SET_MODE from system 255 component 190" in modes[-1]["reason"]


def test_that_a_foreign_command_seen_on_the_link_is_logged_and_our_acks_are_commands(tmp_path: Path) -> None:
    rig = _Rig(tmp_path)
    rig.conn.feed(rig.qgc.encode(rig.qgc.mav.command_long_encode(1, 1, dialect.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0,
                                                                 0, 0, 0, 0, 0, 0, 0)))
    rig.vehicle_says(rig.vehicle.mav.command_ack_encode(dialect.MAV_CMD_NAV_TAKEOFF, dialect.MAV_RESULT_ACCEPTED,
                                                        0, 0, 245, 190))
    events = rig.events()
    assert events[0]["kind"] == "foreign" and events[0]["what"] == "MAV_CMD_NAV_RETURN_TO_LAUNCH from system 255 component 190"
    assert (events[1]["kind"], events[1]["result"]) == ("command", "MAV_RESULT_ACCEPTED")


async def test_that_the_simulators_denied_arm_reaches_the_console_and_events_jsonl_over_udp(tmp_path: Path) -> None:
    """Real simulator, real UDP: AUTO_LAND on the ground, then ARM is denied with PX4's STATUSTEXT."""
    import asyncio
    import time

    import pytest

    from gcs.link import CommandRejected, open_transport
    from gcs.vehicle.proxy import Vehicle
    from hil_sim.server.server import SimServer

    srv = SimServer(listen=["udpin:127.0.0.1:0"], camera_port=None, speed=2.0)
    await srv.start()
    try:
        conn = MavConnection(await open_transport(f"udpout:127.0.0.1:{srv.udp_port(0)}"))
        async with conn:
            log, console = EventLog(tmp_path / EVENT_LOG_NAME, time.monotonic), io.StringIO()
            watch = LinkWatch(conn, log, clock=time.monotonic, console=console).attach()
            vehicle = Vehicle(conn)
            await vehicle.discover(timeout_s=10)
            await vehicle.set_mode("AUTO.LAND")
            with pytest.raises(CommandRejected, match="TEMPORARILY_REJECTED"):
                await vehicle.arm()
            for _ in range(50):  # the STATUSTEXT follows the ack
                if watch.denial_reason(0.0) is not None:
                    break
                await asyncio.sleep(0.05)
            watch.detach()
            log.close()
            vehicle.close()
    finally:
        await srv.aclose()
    assert "autopilot: [CRITICAL] Arming denied: mode AUTO_LAND cannot arm" in console.getvalue()
    events = [json.loads(line) for line in (tmp_path / EVENT_LOG_NAME).read_text().splitlines()]
    denied = [e for e in events if e["kind"] == "command" and e["command"] == "MAV_CMD_COMPONENT_ARM_DISARM"]
    assert denied and denied[-1]["reason"] == "Arming denied: mode AUTO_LAND cannot arm"
    assert denied[-1]["result"] == "MAV_RESULT_TEMPORARILY_REJECTED"


def test_that_a_mode_change_while_disarmed_is_the_autopilots_not_a_failsafe(tmp_path: Path) -> None:
    """PX4 switches AUTO_LAND -> AUTO_LOITER after its auto-disarm: no takeover, no failsafe."""
    rig = _Rig(tmp_path)
    mav = rig.vehicle.mav
    rig.vehicle_says(rig.heartbeat(Px4Mode.AUTO_LAND))
    rig.vehicle_says(mav.heartbeat_encode(2, 12, 1, Px4Mode.AUTO_LOITER.custom_mode, dialect.MAV_STATE_STANDBY))
    mode = [e for e in rig.events() if e["kind"] == "mode"][-1]
    assert mode["mode"] == "AUTO_LOITER" and mode["by"] == "autopilot" and mode["cause"] == "disarmed"
