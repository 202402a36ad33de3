"""The autopilot seam with two implementations: PX4's profile and the tests' fake one (`fake_autopilot.py`).

A HEARTBEAT's custom mode goes to a neutral FlightMode and back to MAV_CMD_DO_SET_MODE params; the
parameters preflight reads have the family's names; failsafe codes mean what the family says; a
Vehicle refuses a setpoint rate the profile forbids; a profile is chosen by name (mission, CLI).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from fake_autopilot import FAKE, FAKE_MODES
from test_vehicle_commands import vehicle_and_autopilot

from aerocommon.px4 import Px4Mode
from gcs.autopilot import (
    PROFILES,
    PX4,
    AutopilotProfile,
    DecodedMode,
    FailsafeAction,
    FlightMode,
    ParamKey,
    profile_named,
    register_profile,
)
from gcs.link import MavConnection, open_transport
from gcs.mission.errors import MissionFileError
from gcs.mission.schema import parse_mission
from gcs.vehicle.proxy import Vehicle
from gcs.vehicle.state import VehicleStateTracker
from mavlink_dialect.codec import dialect

SHORT = Path(__file__).resolve().parent / "data" / "missions" / "e2e_short.yaml"

CUSTOM = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
COMMANDED = (FlightMode.EXTERNAL, FlightMode.HOLD, FlightMode.LAND, FlightMode.TAKEOFF, FlightMode.RETURN,
             FlightMode.MISSION, FlightMode.MANUAL, FlightMode.ALTITUDE, FlightMode.POSITION)


class TestPx4Profile:
    def test_that_px4_satisfies_the_profile_protocol(self) -> None:
        assert isinstance(PX4, AutopilotProfile) and PX4.name == "PX4"

    @pytest.mark.parametrize("mode", COMMANDED)
    def test_that_every_commandable_mode_round_trips_through_the_px4_table(self, mode: FlightMode) -> None:
        base, main, sub = PX4.encode_mode(mode, armed=False)
        px4 = Px4Mode.from_main_sub(int(main), int(sub))
        assert base == CUSTOM and px4 is not None
        decoded = PX4.decode_mode(CUSTOM | dialect.MAV_MODE_FLAG_SAFETY_ARMED, px4.custom_mode)
        assert decoded.mode is mode and decoded.name == px4.px4_name == PX4.mode_name(mode)

    def test_that_px4_names_of_the_mission_modes_are_the_familiar_ones(self) -> None:
        assert [PX4.mode_name(m) for m in (FlightMode.EXTERNAL, FlightMode.HOLD, FlightMode.LAND)] == [
            "OFFBOARD", "AUTO.LOITER", "AUTO.LAND"]
        assert PX4.encode_mode(FlightMode.EXTERNAL, armed=True) == (CUSTOM | dialect.MAV_MODE_FLAG_SAFETY_ARMED, 6, 0)

    def test_that_modes_without_a_neutral_name_are_other_and_undecodable_ones_unknown(self) -> None:
        assert PX4.decode_mode(CUSTOM, Px4Mode.ACRO.custom_mode).mode is FlightMode.OTHER
        assert PX4.decode_mode(CUSTOM, Px4Mode.ACRO.custom_mode).name == "ACRO"
        assert PX4.decode_mode(0, Px4Mode.OFFBOARD.custom_mode).mode is FlightMode.UNKNOWN  # no custom flag
        assert PX4.decode_mode(CUSTOM, 99 << 16).mode is FlightMode.UNKNOWN

    @pytest.mark.parametrize("mode", [FlightMode.OTHER, FlightMode.UNKNOWN])
    def test_that_a_mode_px4_cannot_command_is_refused_by_name(self, mode: FlightMode) -> None:
        with pytest.raises(ValueError, match=f"no mode to command for {mode}"):
            PX4.encode_mode(mode, armed=False)

    def test_that_neutral_and_px4_names_parse_and_others_are_refused(self) -> None:
        assert [PX4.parse_mode(n) for n in ("hold", "EXTERNAL", "OFFBOARD", "AUTO.LOITER", "posctl")] == [
            FlightMode.HOLD, FlightMode.EXTERNAL, FlightMode.EXTERNAL, FlightMode.HOLD, FlightMode.POSITION]
        with pytest.raises(ValueError, match="neither a flight mode .* nor a PX4 mode"):
            PX4.parse_mode("warp")

    def test_that_preflight_parameters_have_px4_names(self) -> None:
        assert [PX4.param_name(k) for k in PX4.preflight_params] == ["COM_OF_LOSS_T", "MPC_THR_HOVER", "THR_MDL_FAC",
                                                                  "MPC_THR_MAX"]
        assert set(PX4.params) == set(ParamKey)  # PX4 names every neutral key
        assert PX4.param_name(ParamKey.OFFBOARD_LOSS_ACTION) == "COM_OBL_RC_ACT"

    def test_that_a_flight_mode_is_its_name(self) -> None:
        assert FlightMode.HOLD == "HOLD" and f"{FlightMode.EXTERNAL}" == "EXTERNAL"
        assert FlightMode.MANUAL.pilot and not FlightMode.HOLD.pilot


class TestVehicleProfile:
    async def test_that_a_setpoint_rate_at_or_below_the_profiles_floor_is_refused(self) -> None:
        async with MavConnection(await open_transport("udpin:127.0.0.1:0")) as conn:
            with pytest.raises(ValueError, match=r"PX4 needs a stream faster than 2 Hz"):
                Vehicle(conn, setpoint_rate_hz=2.0)
            vehicle = Vehicle(conn, setpoint_rate_hz=2.5)
            assert vehicle.profile is PX4 and vehicle.tracker.profile is PX4
            await vehicle.aclose()


class TestPx4Failsafes:
    @pytest.mark.parametrize(("key", "code", "action"), [
        (ParamKey.DATALINK_LOSS_ACTION, 0, FailsafeAction.DISABLED),
        (ParamKey.DATALINK_LOSS_ACTION, 2, FailsafeAction.RETURN),
        (ParamKey.DATALINK_LOSS_ACTION, 6, FailsafeAction.DISARM),
        (ParamKey.RC_LOSS_ACTION, 1, FailsafeAction.HOLD),
        (ParamKey.OFFBOARD_LOSS_ACTION, 0, FailsafeAction.POSITION),
        (ParamKey.OFFBOARD_LOSS_ACTION, 4, FailsafeAction.LAND),
        (ParamKey.OFFBOARD_LOSS_ACTION, 5, FailsafeAction.HOLD),
        (ParamKey.OFFBOARD_LOSS_ACTION, 6, FailsafeAction.TERMINATE),
    ])
    def test_that_px4_codes_mean_what_the_parameter_reference_says(self, key: ParamKey, code: int,
                                                                    action: FailsafeAction) -> None:
        assert PX4.failsafe_action(key, float(code)) is action
        assert PX4.failsafe_value(key, action) == code

    def test_that_unknown_codes_and_keys_are_not_guessed(self) -> None:
        assert PX4.failsafe_action(ParamKey.DATALINK_LOSS_ACTION, 4.0) is FailsafeAction.UNKNOWN  # removed in PX4
        assert PX4.failsafe_action(ParamKey.RC_LOSS_ACTION, 0.0) is FailsafeAction.UNKNOWN  # not valid since 1.14
        assert PX4.failsafe_action(ParamKey.OFFBOARD_LOSS_ACTION, math.nan) is FailsafeAction.UNKNOWN
        with pytest.raises(KeyError):
            PX4.failsafe_action(ParamKey.HOVER_THRUST, 0.5)
        assert PX4.failsafe_value(ParamKey.RC_LOSS_ACTION, FailsafeAction.DISABLED) is None
        assert FailsafeAction.DISARM.drops_vehicle and not FailsafeAction.LAND.drops_vehicle
        assert FailsafeAction.ALTITUDE.needs_rc and not FailsafeAction.HOLD.needs_rc


class TestFakeProfile:
    """The second family: nothing of PX4 may show through the seam."""

    def test_that_the_fake_satisfies_the_profile_protocol_with_names_of_its_own(self) -> None:
        assert isinstance(FAKE, AutopilotProfile) and FAKE.name == "Fakepilot"
        assert set(FAKE.params) == set(ParamKey) and not set(FAKE.params.values()) & set(PX4.params.values())

    @pytest.mark.parametrize("mode", COMMANDED)
    def test_that_every_commandable_mode_round_trips_through_the_fake_numbers(self, mode: FlightMode) -> None:
        base, number, sub = FAKE.encode_mode(mode, armed=True)
        assert (base, sub) == (CUSTOM | dialect.MAV_MODE_FLAG_SAFETY_ARMED, 0.0)
        assert int(number) in FAKE_MODES.values()
        decoded = FAKE.decode_mode(CUSTOM, int(number))
        assert decoded.mode is mode and decoded.name == FAKE.mode_name(mode)
        assert decoded.name != PX4.mode_name(mode)

    def test_that_px4_numbers_and_names_mean_nothing_to_the_fake(self) -> None:
        assert FAKE.decode_mode(CUSTOM, Px4Mode.OFFBOARD.custom_mode).mode is FlightMode.UNKNOWN
        assert FAKE.decode_mode(CUSTOM, FAKE_MODES["FLIP"]) == DecodedMode(FlightMode.OTHER, "FLIP")
        assert FAKE.parse_mode("loiter") is FlightMode.HOLD and FAKE.parse_mode("HOLD") is FlightMode.HOLD
        with pytest.raises(ValueError, match="unknown flight mode 'AUTO.LOITER'"):
            FAKE.parse_mode("AUTO.LOITER")

    def test_that_a_state_tracker_decodes_the_fake_heartbeat(self) -> None:
        mav = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
        tracker = VehicleStateTracker(profile=FAKE)
        hb = mav.heartbeat_encode(dialect.MAV_TYPE_HEXAROTOR, dialect.MAV_AUTOPILOT_GENERIC,
                                  CUSTOM | dialect.MAV_MODE_FLAG_SAFETY_ARMED, FAKE_MODES["GUIDED"],
                                  dialect.MAV_STATE_ACTIVE)
        assert tracker.handle(mav.parse_char(hb.pack(mav)))
        state = tracker.state
        assert (state.mode, state.mode_name, state.armed) == (FlightMode.EXTERNAL, "GUIDED", True)


class TestVehicleThroughTheFake:
    async def test_that_the_vehicle_commands_and_decodes_modes_in_the_fakes_numbers(self) -> None:
        async with vehicle_and_autopilot(custom_mode=FAKE_MODES["POS_STICKS"], profile=FAKE) as (vehicle, ap):
            state = await vehicle.wait_until(lambda s: s.mode is FlightMode.POSITION, 2, "fake position mode")
            assert state.mode_name == "POS_STICKS" and state.mode.pilot
            await vehicle.set_mode(FlightMode.EXTERNAL)
            await vehicle.set_mode("loiter")  # the fake's own name
            set_modes = [c for c in ap.commands if c.command == dialect.MAV_CMD_DO_SET_MODE]
            assert [(c.param1, c.param2, c.param3) for c in set_modes] == [
                (CUSTOM, FAKE_MODES["GUIDED"], 0.0), (CUSTOM, FAKE_MODES["LOITER"], 0.0)]
            with pytest.raises(ValueError, match="unknown flight mode"):
                await vehicle.set_mode("OFFBOARD")  # a PX4 name is not the fake's
            assert len(ap.commands) == 2

    async def test_that_the_vehicle_holds_the_fakes_setpoint_rate_floor(self) -> None:
        async with MavConnection(await open_transport("udpin:127.0.0.1:0")) as conn:
            with pytest.raises(ValueError, match=r"Fakepilot needs a stream faster than 5 Hz"):
                Vehicle(conn, setpoint_rate_hz=4.0, profile=FAKE)
            vehicle = Vehicle(conn, setpoint_rate_hz=4.0)  # PX4's floor is 2 Hz
            await vehicle.aclose()


class TestChoosingAProfile:
    def test_that_px4_is_known_by_name_and_an_unknown_name_lists_the_choices(self) -> None:
        assert PROFILES["px4"] is PX4 and profile_named("PX4") is PX4
        with pytest.raises(ValueError, match=r"unknown autopilot 'ardu'; known: .*px4"):
            profile_named("ardu")

    def test_that_a_registered_profile_is_chosen_by_name_and_a_name_is_not_taken_twice(self) -> None:
        register_profile("fake", FAKE)
        register_profile("fake", FAKE)  # the same again: no change
        assert profile_named("Fake") is FAKE and PROFILES["fake"] is FAKE
        with pytest.raises(ValueError, match="already registered"):
            register_profile("px4", FAKE)

    def test_that_the_mission_names_its_autopilot_from_the_known_ones(self) -> None:
        data = yaml.safe_load(SHORT.read_text())
        assert parse_mission(data).vehicle.autopilot == "px4"
        register_profile("fake", FAKE)
        data["vehicle"] = {**data.get("vehicle", {}), "autopilot": "Fake"}
        assert parse_mission(data).vehicle.autopilot == "fake"
        data["vehicle"]["autopilot"] = "ardu"
        with pytest.raises(MissionFileError, match=r"unknown autopilot 'ardu'; choose one of: .*px4"):
            parse_mission(data)
