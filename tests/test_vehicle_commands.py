"""Vehicle proxy commands and setpoint streams against a small scripted autopilot on real UDP."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import AsyncIterator
from dataclasses import dataclass, field

import pytest

from aerocommon.px4 import Px4Mode
from gcs.autopilot import FlightMode
from gcs.link import (
    CommandRejected,
    CommandTimeout,
    LinkTimeout,
    MavConnection,
    ParamError,
    UdpTransport,
    open_transport,
)
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import dialect

ACCEPTED = dialect.MAV_RESULT_ACCEPTED


@dataclass
class ScriptedAutopilot:
    """Answers each COMMAND_LONG by the next step of its command's script.

    A step is ``"drop"`` (no answer), a MAV_RESULT (one ack), or a list of MAV_RESULTs
    (acks sent one after another, e.g. IN_PROGRESS then ACCEPTED). Without a script: ACCEPTED.
    """

    conn: MavConnection
    script: dict[int, list] = field(default_factory=dict)
    commands: list = field(default_factory=list)
    setpoints: list = field(default_factory=list)
    params: dict[str, tuple[float, int]] = field(default_factory=dict)
    armed: bool = False
    mode: Px4Mode = Px4Mode.POSCTL
    custom_mode: int | None = None  # sent instead of `mode`'s (another autopilot family's mode number)
    gripper_ignore: int = 0
    last_action: int = 0

    def heartbeat(self):
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (dialect.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        custom = self.mode.custom_mode if self.custom_mode is None else self.custom_mode
        return self.conn.mav.heartbeat_encode(dialect.MAV_TYPE_HEXAROTOR, dialect.MAV_AUTOPILOT_PX4, base,
                                              custom, dialect.MAV_STATE_STANDBY)

    def on_message(self, m) -> None:
        t = m.get_type()
        if t == "COMMAND_LONG":
            self.commands.append(m)
            steps = self.script.get(m.command)
            step = steps.pop(0) if steps else ACCEPTED
            if step == "drop":
                return
            if m.command == dialect.MAV_CMD_COMPONENT_ARM_DISARM and step == ACCEPTED:
                self.armed = m.param1 == 1
            for result in step if isinstance(step, list) else [step]:
                asyncio.get_running_loop().call_later(0.02 if isinstance(step, list) else 0, self.conn.send,
                                                      self.conn.mav.command_ack_encode(
                                                          m.command, result, 255 if result == 5 else 0, 0,
                                                          m.get_srcSystem(), m.get_srcComponent()))
        elif t in ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
            self.setpoints.append((asyncio.get_running_loop().time(), m))
        elif t == "PARAM_REQUEST_READ" and m.param_id in self.params:
            self._param_value(m.param_id)
        elif t == "PARAM_SET":
            if m.param_id in self.params and not m.param_id.startswith("RO_"):
                self.params[m.param_id] = (m.param_value, m.param_type)
            if m.param_id in self.params:
                self._param_value(m.param_id)
        elif t == "UG_GRIPPER_COMMAND":
            if self.gripper_ignore > 0:
                self.gripper_ignore -= 1
                return
            self.last_action = m.action
            self.conn.send(self.conn.mav.ug_gripper_status_encode(1_000_000, 0.0, 0.0, math.nan, 2, 0,
                                                                  self.last_action))

    def _param_value(self, name: str) -> None:
        value, ptype = self.params[name]
        self.conn.send(self.conn.mav.param_value_encode(name.encode(), value, ptype, len(self.params), 0))


@contextlib.asynccontextmanager
async def vehicle_and_autopilot(custom_mode: int | None = None,
                                **vehicle_kw) -> AsyncIterator[tuple[Vehicle, ScriptedAutopilot]]:
    gcs_t = await open_transport("udpin:127.0.0.1:0")
    ap_t = await UdpTransport.open(local=("127.0.0.1", 0), remote=gcs_t.local_address)
    ap_conn = MavConnection(ap_t, system_id=1, component_id=1, heartbeat_rate_hz=10,
                            heartbeat_factory=lambda: ap.heartbeat())
    ap = ScriptedAutopilot(ap_conn, custom_mode=custom_mode)
    ap_conn.add_listener(ap.on_message)
    kw = dict(command_timeout_s=0.15, command_retries=3, in_progress_timeout_s=0.5) | vehicle_kw
    async with ap_conn, MavConnection(gcs_t) as gcs:
        vehicle = Vehicle(gcs, **kw)
        await vehicle.wait_connected(timeout_s=5)
        try:
            yield vehicle, ap
        finally:
            await vehicle.aclose()


class TestVehicleCommands:
    async def test_that_arm_is_acked_at_the_first_attempt_with_px4_params(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            await vehicle.arm()
            [cmd] = ap.commands
            assert (cmd.command, cmd.confirmation, cmd.param1, cmd.param2) == (400, 0, 1.0, 0.0)
            assert math.isnan(cmd.param3) and (cmd.target_system, cmd.target_component) == (1, 1)
            state = await vehicle.wait_until(lambda s: s.armed, 2, "armed")
            assert state.mode is FlightMode.POSITION and state.mode.pilot

    async def test_that_a_lost_ack_is_retried_with_increasing_confirmation(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.script[dialect.MAV_CMD_NAV_LAND] = ["drop", "drop", ACCEPTED]
            await vehicle.land()
            assert [c.confirmation for c in ap.commands] == [0, 1, 2]

    @pytest.mark.parametrize(("result", "name"), [
        (dialect.MAV_RESULT_DENIED, "MAV_RESULT_DENIED"),
        (dialect.MAV_RESULT_TEMPORARILY_REJECTED, "MAV_RESULT_TEMPORARILY_REJECTED"),
        (dialect.MAV_RESULT_UNSUPPORTED, "MAV_RESULT_UNSUPPORTED")])
    async def test_that_a_rejection_raises_with_the_mav_result_name(self, result: int, name: str) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.script[dialect.MAV_CMD_DO_SET_MODE] = [result]
            with pytest.raises(CommandRejected) as info:
                await vehicle.set_mode("OFFBOARD")
            assert (info.value.result_name, info.value.command) == (name, dialect.MAV_CMD_DO_SET_MODE)
            assert name in str(info.value) and "MAV_CMD_DO_SET_MODE" in str(info.value)
            assert len(ap.commands) == 1  # a rejection is final: no retry

    async def test_that_no_ack_at_all_times_out_after_all_retries(self) -> None:
        async with vehicle_and_autopilot(command_retries=2) as (vehicle, ap):
            ap.script[dialect.MAV_CMD_NAV_TAKEOFF] = ["drop"] * 10
            with pytest.raises(CommandTimeout) as info:
                await vehicle.takeoff()
            assert info.value.attempts == 3 and len(ap.commands) == 3
            assert isinstance(info.value, TimeoutError)

    async def test_that_in_progress_waits_for_the_final_ack_without_resending(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.script[dialect.MAV_CMD_DO_GRIPPER] = [[dialect.MAV_RESULT_IN_PROGRESS] * 3 + [ACCEPTED]]
            await vehicle.gripper("close", via="do_gripper")
            [cmd] = ap.commands
            assert (cmd.param1, cmd.param2, cmd.target_component) == (1.0, dialect.GRIPPER_ACTION_GRAB, 0)

    async def test_that_in_progress_without_a_final_ack_times_out(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.script[dialect.MAV_CMD_DO_GRIPPER] = [[dialect.MAV_RESULT_IN_PROGRESS]]
            with pytest.raises(CommandTimeout):
                await vehicle.gripper("open", via="do_gripper", in_progress_timeout_s=0.3)
            assert len(ap.commands) == 1

    async def test_that_set_mode_sends_the_profiles_px4_main_and_sub_modes_with_the_armed_flag(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.armed = True
            await vehicle.wait_until(lambda s: s.armed, 2, "armed")
            await vehicle.set_mode(FlightMode.HOLD)
            await vehicle.set_mode("offboard")
            hold, off = ap.commands
            assert (hold.param1, hold.param2, hold.param3) == (1 | 128, 4, 3)
            assert (off.param2, off.param3) == (6, 0)

    async def test_that_message_rates_and_requests_use_px4_params(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_UG_GRIPPER_STATUS, 100.0)
            await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_ATTITUDE, 0)
            await vehicle.request_message(dialect.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert [(c.command, c.param1, c.param2) for c in ap.commands] == [
                (511, 53200, 10_000.0), (511, 30, -1.0), (512, 148, 0.0)]

    async def test_that_params_round_trip_with_px4_bytewise_ints(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.params = {"MIS_TAKEOFF_ALT": (2.5, dialect.MAV_PARAM_TYPE_REAL32),
                         "COM_OBL_RC_ACT": (0.0, dialect.MAV_PARAM_TYPE_INT32),
                         "RO_SERIAL": (0.0, dialect.MAV_PARAM_TYPE_REAL32)}
            assert (await vehicle.get_param("MIS_TAKEOFF_ALT")).value == pytest.approx(2.5)
            await vehicle.set_param("MIS_TAKEOFF_ALT", 1.5)
            assert (await vehicle.get_param("MIS_TAKEOFF_ALT")).value == pytest.approx(1.5)
            assert (await vehicle.set_param("COM_OBL_RC_ACT", 5)).value == 5
            raw = ap.params["COM_OBL_RC_ACT"][0]
            assert raw != 5.0 and (await vehicle.get_param("COM_OBL_RC_ACT")).value == 5
            with pytest.raises(ParamError, match="RO_SERIAL"):
                await vehicle.set_param("RO_SERIAL", 3.0)
            with pytest.raises(LinkTimeout, match="NO_SUCH"):
                await vehicle.get_param("NO_SUCH")

    async def test_that_the_dialect_gripper_command_is_retried_until_the_status_confirms(self) -> None:
        async with vehicle_and_autopilot() as (vehicle, ap):
            ap.gripper_ignore = 2
            await vehicle.gripper("close")
            assert ap.last_action == dialect.UG_GRIPPER_ACTION_CLOSE
            assert vehicle.state.gripper.last_action == dialect.UG_GRIPPER_ACTION_CLOSE
            assert vehicle.state.gripper.closed


class TestSetpointStreaming:
    async def test_that_a_body_velocity_streams_in_body_ned_with_px4_signs(self) -> None:
        async with vehicle_and_autopilot(setpoint_rate_hz=50, deadman_s=1.0) as (vehicle, ap):
            vehicle.set_velocity_body([1.0, 0.5, 0.25], yaw_rate_rad_s=0.2)
            await asyncio.sleep(0.2)
            assert len(ap.setpoints) >= 3
            m = ap.setpoints[-1][1]
            assert (m.coordinate_frame, m.type_mask) == (dialect.MAV_FRAME_BODY_NED, 0x05C7)
            assert (m.vx, m.vy, m.vz) == pytest.approx((1.0, -0.5, -0.25))
            assert m.yaw_rate == pytest.approx(-0.2)

    async def test_that_the_dead_man_stops_the_stream_and_a_new_setpoint_resumes_it(self) -> None:
        async with vehicle_and_autopilot(setpoint_rate_hz=50, deadman_s=0.25) as (vehicle, ap):
            vehicle.set_velocity_enu([0.0, 1.0, 0.0], yaw_rad=0.0)
            await asyncio.sleep(0.6)  # the core stalls: no refresh
            assert vehicle.deadman_trips == 1 and not vehicle.streaming
            n_stalled = len(ap.setpoints)
            # at most one send per 20 ms slot within the 0.25 s dead-man window
            assert 1 <= vehicle.streamer.stream.sent <= 14
            await asyncio.sleep(0.2)
            assert len(ap.setpoints) == n_stalled  # nothing more went out
            m = ap.setpoints[-1][1]
            assert (m.coordinate_frame, m.type_mask) == (dialect.MAV_FRAME_LOCAL_NED, 0x09C7)
            assert (m.vx, m.vy, m.vz) == pytest.approx((1.0, 0.0, 0.0))  # north
            assert m.yaw == pytest.approx(math.pi / 2)  # facing east
            vehicle.set_attitude_thrust([1.0, 0.0, 0.0, 0.0], 0.6)
            await asyncio.sleep(0.1)
            assert vehicle.streaming and len(ap.setpoints) > n_stalled
            att = ap.setpoints[-1][1]
            assert att.get_type() == "SET_ATTITUDE_TARGET" and att.thrust == pytest.approx(0.6)
