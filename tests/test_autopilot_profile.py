"""The autopilot seam: PX4's profile decodes and encodes modes on the one PX4 mode table.

A HEARTBEAT's custom mode goes to a neutral FlightMode and back to MAV_CMD_DO_SET_MODE params; the
parameters preflight reads have PX4 names; a Vehicle refuses a setpoint rate the profile forbids.
"""

from __future__ import annotations

import pytest

from aerocommon.px4 import Px4Mode
from gcs.autopilot import PX4, AutopilotProfile, FlightMode, ParamKey
from gcs.link import MavConnection, open_transport
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import dialect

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
        assert [PX4.param_name(k) for k in PX4.preflight_params] == ["COM_OF_LOSS_T", "MPC_THR_HOVER"]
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
