"""Issue 23 item 6: `aerograsp identify` under `aerograsp run`'s rules: confirmation, preflight, yield, progress.

Real UDP on 127.0.0.1 against a small PX4-like vehicle (tests/identify_autopilot.py) that records
everything the GCS sent, so "nothing after the takeover" is read from what the vehicle received.
"""

from __future__ import annotations

import argparse

import pytest
from identify_autopilot import EST_OK, SAFE_PARAMS, flying_autopilot

from aerocommon.constants import ExitCode
from gcs import cli
from gcs.link import MavConnection
from gcs.sysid.command import IdentifyOptions, identify
from gcs.sysid.fly import identify_vehicle
from gcs.sysid.guard import FlightEnded
from gcs.sysid.preflight import NotConfirmed, PreflightRefused, link_is_loopback
from gcs.sysid.progress import Progress
from mavlink_dialect.codec import dialect

SHORT = {"altitude_m": 0.3, "pre_s": 0.3, "hold_s": 1.2, "post_s": 0.3, "connect_timeout_s": 5.0}
SETPOINTS = ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET")


async def _identify(url: str, axes: tuple[str, ...] = ("x",), **kw: object) -> list[object]:
    return await identify_vehicle(url, axes, progress=Progress(live=False), **{**SHORT, **kw})  # type: ignore[arg-type]


class TestConfirmation:
    @pytest.mark.parametrize(("url", "loopback"), [
        ("udpin:127.0.0.1:24540", True), ("udpout:127.0.0.1:24540", True), ("tcp:localhost:5760", True),
        ("udpin:[::1]:24540", True), ("udpin:0.0.0.0:24540", False), ("udpin::24540", False),
        ("udpout:192.168.1.20:24550", False), ("tcp:px4.local:5760", False), ("/dev/ttyACM0:921600", False),
    ])
    def test_that_only_a_loopback_address_is_loopback(self, url: str, loopback: bool) -> None:
        assert link_is_loopback(url) is loopback

    def test_that_a_non_loopback_link_without_the_flag_is_refused_before_anything_opens(
            self, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
        async def must_not_open(*args: object, **kw: object) -> MavConnection:
            raise AssertionError("identify opened the link without --yes-it-flies")

        monkeypatch.setattr(MavConnection, "open", must_not_open)
        assert cli.main(["identify", "--connect", "udpin:0.0.0.0:24540"]) == ExitCode.BAD_INPUT
        err = capsys.readouterr().err
        for words in ("not a loopback link", "FLIES the vehicle", "it arms", "takes off", "lands",
                      "aerograsp identify --connect udpin:0.0.0.0:24540 --yes-it-flies"):
            assert words in err, err

    async def test_that_a_loopback_vehicle_that_is_not_the_simulator_needs_the_flag_and_gets_no_command(self) -> None:
        async with flying_autopilot(simulator_marker=False) as (ap, url):
            with pytest.raises(NotConfirmed, match="does not identify as the bundled simulator"):
                await _identify(url)
        # it only asked who the autopilot is: no parameter, no mode, no arm, no setpoint
        assert ap.commands() == [dialect.MAV_CMD_REQUEST_MESSAGE]
        assert not [m for _, m in ap.received if m.get_type() in (*SETPOINTS, "PARAM_REQUEST_READ", "PARAM_SET")]
        assert "armed" not in ap.events

    def test_that_the_flag_is_parsed_and_the_help_says_it_flies(self) -> None:
        parser = cli.build_parser()
        ns = parser.parse_args(["identify", "--connect", "udpin:0.0.0.0:24540", "--yes-it-flies"])
        assert IdentifyOptions.from_namespace(ns).yes_it_flies
        (subs,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        sub = subs.choices["identify"]
        text = " ".join(sub.format_help().split())
        assert "FLIES THE VEHICLE" in text and "--yes-it-flies" in text and "exit codes:" in text


class TestPreflight:
    @pytest.mark.parametrize(("change", "words"), [
        ({"params": {**SAFE_PARAMS, "COM_OBL_RC_ACT": 7.0}}, "COM_OBL_RC_ACT = 7 (disarm)"),
        ({"params": {**SAFE_PARAMS, "NAV_DLL_ACT": 0.0}}, "the data-link-loss failsafe is disabled"),
        ({"params": {**SAFE_PARAMS, "COM_OF_LOSS_T": 10.0}}, "COM_OF_LOSS_T = 10 s, must be in (0, 1] s"),
        ({"estimator_flags": EST_OK | dialect.ESTIMATOR_GPS_GLITCH}, "estimator not healthy"),
    ])
    async def test_that_a_refused_preflight_stops_before_arming(self, change: dict[str, object], words: str,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
        async with flying_autopilot(**change) as (ap, url):
            with pytest.raises(PreflightRefused, match="preflight refused") as info:
                await _identify(url, yes_it_flies=True)
        assert any(words in p for p in info.value.problems), info.value.problems
        assert "preflight REFUSED: " in capsys.readouterr().err
        sent = ap.commands()
        assert dialect.MAV_CMD_COMPONENT_ARM_DISARM not in sent and dialect.MAV_CMD_DO_SET_MODE not in sent
        assert not [m for _, m in ap.received if m.get_type() in SETPOINTS]


class TestFlight:
    async def test_that_the_bundled_simulator_flies_without_the_flag_with_progress(
            self, capsys: pytest.CaptureFixture[str]) -> None:
        async with flying_autopilot(simulator_marker=True) as (ap, url):
            fits = await _identify(url, ("x", "z"))
        assert [f.axis for f in fits] == ["x", "z"]  # type: ignore[attr-defined]
        for f in fits:
            assert f.k == pytest.approx(1.0, abs=0.15) and 0.1 < f.tau_s < 0.5, f  # type: ignore[attr-defined]
        err = capsys.readouterr().err
        for words in ("preflight: NAV_DLL_ACT = 2 (return)", "preflight: COM_OF_LOSS_T = 1 s",
                      "identify: axis x (1/2): step +0.50 m/s for 1.2 s", "identify: axis x (1/2): fitted k",
                      "identify: axis z (2/2): fitted k", "identify: landing", "identify: landed and disarmed"):
            assert words in err, err
        assert "landed" in ap.events and dialect.MAV_CMD_NAV_LAND in ap.commands()

    @pytest.mark.parametrize("script", [
        {"takeover_after_s": 1.8},  # armed at t=0, the climb to 0.3 m ends near 1 s, the x step's hold from ~1.3 s
        {"takeover_after_s": 0.0},  # the moment it is armed, maybe before the GCS saw the armed HEARTBEAT
        {"takeover_on_offboard": True},  # on the ground, before the GCS could arm
    ], ids=["mid-step", "at-arming", "before-arming"])
    async def test_that_a_pilot_takeover_stops_every_setpoint_and_command(
            self, script: dict[str, object], capsys: pytest.CaptureFixture[str]) -> None:
        async with flying_autopilot(**script) as (ap, url):
            with pytest.raises(FlightEnded) as info:
                await _identify(url, ("x", "y"), yes_it_flies=True)
            t_switch = ap.events["takeover"]
            received = list(ap.received)
        assert info.value.kind == "pilot_takeover" and not info.value.link_lost
        assert "RC channel 5 moved 1000 -> 2000 us; the pilot switched to POSITION" in str(info.value)
        after = [m for t, m in received if t > t_switch]
        assert not [m for m in after if m.get_type() == "COMMAND_LONG"], after  # no LAND, no mode, no arm
        late = [m for t, m in received if t > t_switch + 0.05 and m.get_type() in SETPOINTS]
        assert late == [], f"{len(late)} setpoints more than 50 ms after the takeover"
        if "takeover_on_offboard" in script:
            assert "armed" not in ap.events  # it never armed after the pilot's switch
        assert "fitted" not in capsys.readouterr().err  # the x step never finished

    async def test_that_a_lost_link_stops_sending_and_is_a_link_failure(self) -> None:
        async with flying_autopilot(silent_after_s=1.8) as (ap, url):
            with pytest.raises(FlightEnded) as info:
                await _identify(url, yes_it_flies=True)
            ended = ap.events["silent"]
            after = [(t, m) for t, m in ap.received if t > ended]
        assert info.value.link_lost and info.value.kind == "link_lost"
        assert not [m for _, m in after if m.get_type() == "COMMAND_LONG"]  # no LAND into a dead link
        # the proxy's dead-man stops the stream 0.5 s after the loop's last refresh; nothing once the guard fired
        assert not [m for t, m in after if t > ended + 3.5 and m.get_type() in SETPOINTS]


class TestCommand:
    def test_that_a_takeover_is_exit_1_and_says_who(self, monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
        from gcs.planner import events as ev

        async def taken(*args: object, **kw: object) -> list[object]:
            raise FlightEnded(ev.PilotTakeover(3.0, "POSITION", "RC channel 5 moved 1000 -> 2000 us; the pilot "
                                                                "switched to POSITION"))

        monkeypatch.setattr("gcs.sysid.fly.identify_vehicle", taken)
        assert identify(IdentifyOptions("udpin:127.0.0.1:24540", yes_it_flies=True)) == ExitCode.FAILED
        err = capsys.readouterr().err
        assert "pilot takeover: RC channel 5 moved" in err and "no setpoint, mode, arm or LAND was sent" in err

    def test_that_a_lost_link_is_exit_3_and_a_refused_preflight_exit_1(self, monkeypatch: pytest.MonkeyPatch,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
        from gcs.planner import events as ev

        errors: list[Exception] = [FlightEnded(ev.LinkLost(3.0, 3.0)), PreflightRefused(["battery at 12 %"])]

        async def fails(*args: object, **kw: object) -> list[object]:
            raise errors.pop(0)

        monkeypatch.setattr("gcs.sysid.fly.identify_vehicle", fails)
        options = IdentifyOptions("udpin:127.0.0.1:24540")
        assert identify(options) == ExitCode.LINK
        assert "link lost" in capsys.readouterr().err
        assert identify(options) == ExitCode.FAILED
        assert "preflight refused: battery at 12 %; nothing was armed" in capsys.readouterr().err
