"""The simulator's MAVLink face over real UDP on 127.0.0.1, on the real Simulation.

Most tests drive the simulator in lockstep from a small raw-socket peer (the aerograsp codec,
UG_SIM_LOCKSTEP grants), so they run faster than real time and deterministically. One test flies
with pymavlink's ``mavutil`` as a second third-party client at a speed factor.
"""

from __future__ import annotations

import asyncio
import math
import os
import socket
import time
from collections.abc import Callable, Iterator
from contextlib import asynccontextmanager
from typing import Any

import pytest

from aerocommon.px4 import Px4Mode
from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import FaultsConfig, SimConfig, VehicleParams
from hil_sim.px4.autopilot import AutopilotConfig
from hil_sim.px4.gripper_commands import RESULT_CANCELLED
from hil_sim.server.server import SimServer
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec
from mavlink_dialect.gripper_contract import COMPONENT_ID as GRIPPER

NAN = float("nan")
HOLD = Px4Mode.AUTO_LOITER.custom_mode
OFFBOARD = Px4Mode.OFFBOARD.custom_mode
LAND = Px4Mode.AUTO_LAND.custom_mode
VEL_YAWRATE_MASK = 0x05C7  # velocity + yaw rate (MAVSDK set_velocity_body)


class Peer:
    """A GCS on a plain UDP socket: sends with the aerograsp codec, grants lockstep time."""

    def __init__(self, sysid: int = 255) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.codec = MavCodec(sysid, 190)
        self.mav = self.codec.mav
        self.peer: tuple[str, int] | None = None
        self.t_us = 0
        self.log: list[Any] = []
        self._backlog: list[Any] = []  # messages after a match in the same datagram (frames are packed)

    def close(self) -> None:
        self.sock.close()

    def _recv_some(self) -> list[Any]:
        if self._backlog:
            msgs, self._backlog = self._backlog, []
            return msgs
        try:
            data, addr = self.sock.recvfrom(65536)
        except TimeoutError:
            return []
        self.peer = self.peer or addr
        msgs = self.codec.feed(data)
        self.log.extend(msgs)
        return msgs

    def wait_for(self, pred: Callable[[Any], bool], timeout_s: float = 5.0) -> Any:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msgs = self._recv_some()
            for i, m in enumerate(msgs):
                if pred(m):
                    self._backlog = msgs[i + 1:] + self._backlog
                    return m
        return None

    def send(self, msg: Any) -> None:
        assert self.peer is not None, "no datagram from the simulator yet"
        self.sock.sendto(self.codec.encode(msg), self.peer)

    def send_raw(self, data: bytes) -> None:
        assert self.peer is not None
        self.sock.sendto(data, self.peer)

    def step(self, dt_s: float, each: Callable[[Peer], None] | None = None, tick_s: float = 0.05) -> list[Any]:
        """Grant ``dt_s`` of vehicle time in ticks of ``tick_s``; call ``each`` before every tick."""
        got: list[Any] = []
        n = max(1, round(dt_s / tick_s))
        for _ in range(n):
            if each is not None:
                each(self)
            self.t_us += round(tick_s * 1e6)
            self.send(self.mav.ug_sim_lockstep_encode(1, 1, self.t_us, 0))
            target = self.t_us
            end = time.monotonic() + 10.0
            while time.monotonic() < end:
                msgs = self._recv_some()
                got.extend(msgs)
                if any(m.get_type() == "UG_SIM_LOCKSTEP" and m.time_usec >= target - 1000 for m in msgs):
                    break
            else:
                raise AssertionError(f"no lockstep echo for {target} us")
        return got

    def command(self, cmd: int, *params: float, target: int = 1) -> Any:
        p = list(params) + [0.0] * (7 - len(params))
        while self._recv_some():  # older acks must not answer this command
            pass
        self.send(self.mav.command_long_encode(target, 1, cmd, 0, *p))
        return self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 2.0)

    def velocity_body(self, fwd: float, right: float, down: float, yaw_rate: float = 0.0) -> None:
        self.send(self.mav.set_position_target_local_ned_encode(
            0, 1, 1, mav.MAV_FRAME_BODY_NED, VEL_YAWRATE_MASK, 0, 0, 0, fwd, right, down, 0, 0, 0, 0, yaw_rate))

    def texts(self) -> list[str]:
        """STATUSTEXTs received, chunked ones (MAVLink 2 id/chunk_seq) joined."""
        out: list[str] = []
        parts: dict[int, list[str]] = {}
        for m in self.log:
            if m.get_type() != "STATUSTEXT":
                continue
            if m.id == 0:
                out.append(m.text)
                continue
            parts.setdefault(m.id, []).append(m.text)
            if len(m.text) < 50:
                out.append("".join(parts.pop(m.id)))
        return out

    def last(self, kind: str, msgs: list[Any] | None = None) -> Any:
        """The newest ``kind`` from the autopilot (a HEARTBEAT may come from the gripper component too)."""
        for m in reversed(self.log if msgs is None else msgs):
            if m.get_type() == kind and (kind != "HEARTBEAT" or m.get_srcComponent() == 1):
                return m
        return None


@asynccontextmanager
async def lockstep_sim(config: SimConfig | None = None, **kw: Any) -> Iterator[tuple[SimServer, Peer]]:
    peer = Peer()
    srv = SimServer(config, listen=[f"udpout:127.0.0.1:{peer.port}"], lockstep=True, camera_port=None,
                    unix_epoch_s=1.7e9, **kw)
    await srv.start()
    try:
        # The first heartbeat (vehicle time 0) tells the peer where the simulator is.
        hb = await asyncio.to_thread(peer.wait_for, lambda m: m.get_type() == "HEARTBEAT", 5.0)
        assert hb is not None
        yield srv, peer
    finally:
        await srv.aclose()
        peer.close()


async def run(fn: Callable[..., Any], *args: Any) -> Any:
    return await asyncio.to_thread(fn, *args)


def takeoff_offboard(p: Peer, climb_s: float = 2.0) -> None:
    """Stream body velocity setpoints, switch to OFFBOARD, arm and climb at 1 m/s."""
    p.step(0.3, lambda q: q.velocity_body(0, 0, -1.0))
    ack = p.command(mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    ack = p.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    p.step(climb_s, lambda q: q.velocity_body(0, 0, -1.0))


class TestIdentityAndStreams:
    async def test_that_heartbeat_and_default_streams_look_like_px4_onboard(self) -> None:
        async with lockstep_sim() as (_srv, p):
            msgs = await run(p.step, 2.0)
        # the autopilot is component 1; the gripper its own component (HEARTBEAT + UG_GRIPPER_STATUS)
        grip = [m for m in msgs if m.get_srcComponent() == GRIPPER]
        assert {m.get_type() for m in grip} == {"HEARTBEAT", "UG_GRIPPER_STATUS"}
        assert sum(m.get_type() == "UG_GRIPPER_STATUS" for m in grip) == pytest.approx(200, rel=0.1)
        assert grip[0].get_type() != "HEARTBEAT" or grip[0].type == mav.MAV_TYPE_GRIPPER
        msgs = [m for m in msgs if m.get_srcComponent() != GRIPPER]
        hb = [m for m in msgs if m.get_type() == "HEARTBEAT"]
        assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in msgs)
        assert hb and hb[-1].autopilot == mav.MAV_AUTOPILOT_PX4 and hb[-1].type == mav.MAV_TYPE_HEXAROTOR
        assert hb[-1].custom_mode == HOLD and hb[-1].base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert hb[-1].system_status == mav.MAV_STATE_STANDBY
        counts: dict[str, int] = {}
        for m in msgs:
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        # Two vehicle seconds at PX4's onboard rates (+-10 %).
        for kind, hz in [("ATTITUDE", 100), ("ATTITUDE_QUATERNION", 50), ("LOCAL_POSITION_NED", 30),
                         ("GLOBAL_POSITION_INT", 50), ("EXTENDED_SYS_STATE", 5),
                         ("SYS_STATUS", 5), ("HEARTBEAT", 1)]:
            assert counts.get(kind, 0) == pytest.approx(2 * hz, rel=0.1, abs=1), kind
        for kind in ("HOME_POSITION", "BATTERY_STATUS", "SYSTEM_TIME", "ALTITUDE"):
            assert counts.get(kind, 0) >= 1, kind
        # Vehicle time in the time fields: nothing later than the granted 2 s.
        ms = [m.time_boot_ms for m in msgs if hasattr(m, "time_boot_ms")]
        assert max(ms) <= 2000 and min(ms) >= 0
        gpi = p.last("GLOBAL_POSITION_INT", msgs)
        assert gpi.lat == pytest.approx(49.6266e7, abs=10) and gpi.alt == pytest.approx(300_066, abs=50)
        st = p.last("SYS_STATUS", msgs)
        assert st.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK

    async def test_that_message_interval_and_request_message_are_honoured(self) -> None:
        async with lockstep_sim() as (_srv, p):
            ack = await run(p.command, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 100_000)
            assert ack.result == mav.MAV_RESULT_ACCEPTED
            ack = await run(p.command, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_UG_GRIPPER_STATUS, -1)
            assert ack.result == mav.MAV_RESULT_UNSUPPORTED  # a stock PX4 knows no gripper dialect
            msgs = await run(p.step, 1.0)
            assert sum(m.get_type() == "ATTITUDE" for m in msgs) == pytest.approx(10, abs=1)
            assert all(m.get_srcComponent() == GRIPPER for m in msgs if m.get_type() == "UG_GRIPPER_STATUS")
            ack = await run(p.command, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert ack.result == mav.MAV_RESULT_ACCEPTED
            ver = p.last("AUTOPILOT_VERSION") or await run(p.wait_for, lambda m: m.get_type() == "AUTOPILOT_VERSION", 1.0)
            assert ver is not None and ver.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            ack = await run(p.command, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
            assert ack.result == mav.MAV_RESULT_UNSUPPORTED


class TestParameters:
    async def test_that_params_list_read_and_set_like_px4(self) -> None:
        import struct

        async with lockstep_sim() as (srv, p):
            p.send(p.mav.param_request_list_encode(1, 1))
            await run(p.step, 0.1)
            values = {m.param_id: m for m in p.log if m.get_type() == "PARAM_VALUE"}
            assert {"COM_OF_LOSS_T", "COM_OBL_RC_ACT", "MIS_TAKEOFF_ALT", "MPC_THR_HOVER",
                    "COM_DISARM_LAND", "MPC_LAND_SPEED"} <= set(values)
            assert values["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)
            count = values["COM_OF_LOSS_T"].param_count
            assert len(values) == count
            p.send(p.mav.param_set_encode(1, 1, b"COM_OF_LOSS_T", 2.5, mav.MAV_PARAM_TYPE_REAL32))
            m = await run(p.wait_for, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "COM_OF_LOSS_T")
            assert m.param_value == pytest.approx(2.5)
            # PX4 carries integers bytewise in the float.
            wire = struct.unpack("<f", struct.pack("<i", 4))[0]
            p.send(p.mav.param_set_encode(1, 1, b"COM_OBL_RC_ACT", wire, mav.MAV_PARAM_TYPE_INT32))
            m = await run(p.wait_for, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "COM_OBL_RC_ACT")
            assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 4
            assert srv.autopilot.commander.params["COM_OBL_RC_ACT"] == 4
            p.send(p.mav.param_request_read_encode(1, 1, b"MIS_TAKEOFF_ALT", -1))
            m = await run(p.wait_for, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MIS_TAKEOFF_ALT")
            assert m.param_value == pytest.approx(2.5)


class TestCommandsAndModes:
    async def test_that_takeoff_hold_land_and_auto_disarm_follow_px4(self) -> None:
        async with lockstep_sim() as (srv, p):
            ack = await run(p.command, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN)
            assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED  # disarmed
            assert (await run(p.command, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN)).result == 0
            assert (await run(p.command, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN)).result == 0
            await run(p.step, 5.0)
            hb = p.last("HEARTBEAT")
            z = srv.sim.truth().position_m[2]
            assert hb.custom_mode == HOLD and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
            assert z == pytest.approx(0.066 + 2.5, abs=0.2)  # MIS_TAKEOFF_ALT above home
            ack = await run(p.command, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
            assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED  # in the air
            text = await run(p.wait_for, lambda m: m.get_type() == "STATUSTEXT" and "not landed" in m.text, 1.0)
            assert text is not None
            assert (await run(p.command, mav.MAV_CMD_NAV_LAND, 0, 0, 0, NAN)).result == 0
            msgs = await run(p.step, 10.0)
            landed = [m for m in msgs if m.get_type() == "EXTENDED_SYS_STATE"]
            assert any(m.landed_state == mav.MAV_LANDED_STATE_LANDING for m in landed)
            assert landed[-1].landed_state == mav.MAV_LANDED_STATE_ON_GROUND
            hb = p.last("HEARTBEAT", msgs)
            assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED  # COM_DISARM_LAND = 2 s
            assert any(m.get_type() == "STATUSTEXT" and "auto-disarm" in m.text for m in msgs)

    async def test_that_offboard_needs_a_setpoint_stream_and_flies_body_velocity(self) -> None:
        cfg = SimConfig(vehicle=VehicleParams(start_yaw_rad=0.6))
        async with lockstep_sim(cfg) as (srv, p):
            ack = await run(p.command, mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)
            assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
            assert await run(p.wait_for, lambda m: m.get_type() == "STATUSTEXT" and "Offboard" in m.text, 1.0)
            await run(takeoff_offboard, p)
            z = srv.sim.truth().position_m[2]
            assert z > 1.0
            x0, y0, _ = srv.sim.truth().position_m
            await run(p.step, 3.0, lambda q: q.velocity_body(1.0, 0.0, 0.0))
            x1, y1, _ = srv.sim.truth().position_m
            d = math.atan2(y1 - y0, x1 - x0)
            assert math.hypot(x1 - x0, y1 - y0) > 1.5
            assert d == pytest.approx(0.6, abs=0.1)  # body forward = ENU yaw 0.6 rad
            await run(p.step, 2.0, lambda q: q.velocity_body(0.0, 0.0, 0.0, 0.5))  # yaw rate, clockwise
            yaw = srv.autopilot.snapshot.yaw_enu_rad
            assert yaw < 0.6 - 0.4  # NED yaw rate +0.5 rad/s turns right (ENU yaw decreases)


class TestFailsafe:
    # ideal: no RC, so the manual action 0 (Position) falls back to Hold; px4: a safety pilot's RC is
    # linked, and PX4 hands the vehicle to Position mode
    @pytest.mark.parametrize(("preset", "action", "expect"), [
        ("ideal", 0, HOLD), ("ideal", 4, LAND), ("px4", 0, Px4Mode.POSCTL.custom_mode), ("px4", 4, LAND)])
    async def test_that_setpoint_loss_leaves_offboard_within_com_of_loss_t(self, preset: str, action: int,
                                                                           expect: int) -> None:
        ap = AutopilotConfig(params={"COM_OBL_RC_ACT": action})
        cfg = SimConfig(realism=RealismConfig(preset=preset))  # type: ignore[arg-type]
        async with lockstep_sim(cfg, autopilot=ap) as (srv, p):
            await run(takeoff_offboard, p, 1.5)
            t_stop = p.t_us * 1e-6  # the last setpoint went out just before this grant
            seen: list[tuple[float, Px4Mode, float]] = []
            msgs = await run(p.step, 3.0, lambda q: seen.append(
                (q.t_us * 1e-6, srv.autopilot.commander.mode, srv.sim.truth().position_m[2])))
            end = srv.sim.truth()
        t_leave, _, z_leave = next(s for s in seen if s[1] is not Px4Mode.OFFBOARD)
        assert 1.0 - 0.1 <= t_leave - t_stop <= 1.0 + 0.5  # COM_OF_LOSS_T = 1 s (+ 0.5 s allowed)
        modes = [m.custom_mode for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
        assert modes[-1] == expect
        assert any("offboard" in m.text.lower() for m in msgs if m.get_type() == "STATUSTEXT")
        if expect != LAND:  # brakes from the 1 m/s climb and holds (Position with centred sticks too)
            assert abs(end.position_m[2] - z_leave) < 0.6 and abs(end.velocity_m_s[2]) < 0.2
        else:  # descends at MPC_LAND_SPEED
            assert end.position_m[2] < z_leave - 0.3 and end.velocity_m_s[2] < -0.3


class TestBadInput:
    async def test_that_garbage_foreign_frames_unknown_commands_and_bad_setpoints_are_survived(self) -> None:
        import random

        rng = random.Random(3)
        async with lockstep_sim() as (srv, p):
            for _ in range(50):
                p.send_raw(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))))
            p.send_raw(b"\xfd" + bytes(20))  # a truncated MAVLink 2 header
            # Over UDP the parser is a byte stream: a garbage tail may swallow the next frame or
            # two (as in PX4 and mavutil); a GCS's next heartbeats resync it.
            for _ in range(3):
                p.send(p.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
            # A frame for another system: must be ignored (no ack, not armed).
            p.send(p.mav.command_long_encode(42, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
            ack = await run(p.wait_for, lambda m: m.get_type() == "COMMAND_ACK", 0.5)
            assert ack is None and not srv.autopilot.commander.armed
            assert srv.autopilot.stats.foreign_target >= 1
            ack = await run(p.command, 31337)
            assert ack.result == mav.MAV_RESULT_UNSUPPORTED
            # Out of range: 50 m/s, a non-unit quaternion, an unsupported frame.
            p.send(p.mav.set_position_target_local_ned_encode(0, 1, 1, 1, 0x0DC7, 0, 0, 0, 50, 0, 0, 0, 0, 0, 0, 0))
            p.send(p.mav.set_attitude_target_encode(0, 1, 1, 0, [2, 0, 0, 0], 0, 0, 0, 0.5))
            p.send(p.mav.set_position_target_local_ned_encode(0, 1, 1, 9, 0x05C7, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0))
            msgs = await run(p.step, 1.5)
            texts = p.texts()
            assert any("velocity" in t and "out of range" in t for t in texts), texts
            assert any("quaternion" in t for t in texts), texts
            assert any("frame 9 unsupported" in t for t in texts), texts
            assert any("31337" in t for t in texts), texts
            assert srv.autopilot.stats.rejected_setpoints == 3
            assert not srv.autopilot.commander.offboard_signal(srv.sim.t_s)
            assert srv.links[0].codec.stats.bad_frames > 0
            assert sum(m.get_type() == "HEARTBEAT" for m in msgs) >= 1  # still running


class TestGripper:
    async def test_that_do_gripper_acks_like_px4_payload_deliverer(self) -> None:
        async with lockstep_sim() as (srv, p):
            grab = mav.MAV_CMD_DO_GRIPPER
            ack = await run(p.command, grab, 1, mav.GRIPPER_ACTION_RELEASE)
            assert ack.result == mav.MAV_RESULT_ACCEPTED  # already open
            ack = await run(p.command, grab, 1, mav.GRIPPER_ACTION_GRAB)
            assert ack.result == mav.MAV_RESULT_IN_PROGRESS
            ack = await run(p.command, grab, 1, mav.GRIPPER_ACTION_GRAB)
            assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
            msgs = await run(p.step, 3.2)  # PD_GRIPPER_TO = 3 s
            acks = [m.result for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == grab]
            assert acks[-1] == mav.MAV_RESULT_ACCEPTED and mav.MAV_RESULT_IN_PROGRESS in acks[:-1]
            st = [m for m in msgs if m.get_type() == "UG_GRIPPER_STATUS"]
            assert st[-1].beta < st[0].beta and st[-1].last_action == mav.UG_GRIPPER_ACTION_CLOSE
            ack = await run(p.command, grab, 1, mav.GRIPPER_ACTION_RELEASE)
            assert ack.result == mav.MAV_RESULT_IN_PROGRESS
            ack = await run(p.command, grab, 1, mav.GRIPPER_ACTION_GRAB)  # cancels the release
            acks = [m.result for m in p.log if m.get_type() == "COMMAND_ACK" and m.command == grab]
            assert RESULT_CANCELLED in acks[-3:]
            ack = await run(p.command, grab, 1, 7)
            assert ack.result == mav.MAV_RESULT_DENIED
            p.send(p.mav.ug_gripper_command_encode(1, 1, mav.UG_GRIPPER_ACTION_OPEN))  # PX4 knows no dialect
            msgs = await run(p.step, 0.2)
            assert p.last("UG_GRIPPER_STATUS", msgs).last_action == mav.UG_GRIPPER_ACTION_CLOSE
            p.send(p.mav.ug_gripper_command_encode(1, GRIPPER, mav.UG_GRIPPER_ACTION_OPEN))  # the gripper does
            msgs = await run(p.step, 0.2)
            assert p.last("UG_GRIPPER_STATUS", msgs).last_action == mav.UG_GRIPPER_ACTION_OPEN
            ack = next(m for m in msgs if m.get_type() == "COMMAND_ACK" and m.get_srcComponent() == GRIPPER)
            assert (ack.command, ack.result) == (mav.MAVLINK_MSG_ID_UG_GRIPPER_COMMAND, mav.MAV_RESULT_IN_PROGRESS)
            assert not srv.sim.gripper.close_commanded


class TestLockstep:
    @staticmethod
    async def _script(seed: int) -> list[tuple]:
        cfg = SimConfig()
        async with lockstep_sim(cfg, seed=seed) as (_srv, p):
            await run(takeoff_offboard, p, 1.0)
            await run(p.step, 1.0, lambda q: q.velocity_body(0.5, 0.3, 0.0, 0.2))
            return [(m.time_boot_ms, m.x, m.y, m.z, m.vx) for m in p.log if m.get_type() == "LOCAL_POSITION_NED"]

    async def test_that_lockstep_runs_are_deterministic(self) -> None:
        a = await self._script(1)
        b = await self._script(1)
        assert len(a) > 60 and a == b

    async def test_that_time_stops_without_grants_and_release_resumes_real_time(self) -> None:
        async with lockstep_sim() as (srv, p):
            await run(p.step, 0.2)
            t0 = srv.sim.t_s
            await asyncio.sleep(0.3)
            assert srv.sim.t_s == pytest.approx(t0)  # waits for the next grant
            p.send(p.mav.ug_sim_lockstep_encode(1, 1, 0, 0))  # release
            await asyncio.sleep(0.6)
            assert srv.sim.t_s > t0 + 0.3
            assert not srv.clock.lockstep


class TestFaultsOnTheLink:
    async def test_that_a_link_drop_silences_both_directions_for_its_window(self) -> None:
        cfg = SimConfig(faults=FaultsConfig(link_drop_start_s=1.0, link_drop_duration_s=1.0, downlink_latency_s=0.1))
        async with lockstep_sim(cfg) as (srv, p):
            msgs = await run(p.step, 3.0)
            ack = None
        ts = sorted(m.time_boot_ms for m in msgs if hasattr(m, "time_boot_ms"))
        assert ts
        assert not any(1000 <= t < 2000 for t in ts)
        assert any(t >= 2000 for t in ts) and any(t < 1000 for t in ts)
        assert srv.faults.stats.dropped_by_outage > 0
        assert ack is None


    async def test_that_loss_per_direction_drops_commands_and_telemetry(self) -> None:
        cfg = SimConfig(faults=FaultsConfig(uplink_loss=1.0, downlink_loss=0.5))
        async with lockstep_sim(cfg, seed=3) as (srv, p):
            p.send(p.mav.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
            msgs = await run(p.step, 2.0)  # the uplink loses the command; lockstep grants bypass faults
            ack = next((m for m in msgs if m.get_type() == "COMMAND_ACK"), None)
        assert ack is None and not srv.autopilot.commander.armed
        n_att = sum(m.get_type() == "ATTITUDE" for m in msgs)
        assert n_att == pytest.approx(100, abs=20)  # half of 2 s x 100 Hz
        assert srv.faults.stats.uplink_lost >= 1 and srv.faults.stats.downlink_lost > 300


class TestSerialPty:
    async def test_that_the_pty_carries_the_same_mavlink(self) -> None:
        peer = Peer()
        srv = SimServer(listen=[f"udpout:127.0.0.1:{peer.port}"], serial_pty=True, camera_port=None, speed=4.0)
        await srv.start()
        try:
            assert srv.pty_device and os.path.exists(srv.pty_device)
            fd = os.open(srv.pty_device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            codec = MavCodec(255, 190)
            got: list[Any] = []
            end = time.monotonic() + 5.0
            while time.monotonic() < end and not any(m.get_type() == "HEARTBEAT" for m in got):
                await asyncio.sleep(0.05)
                try:
                    got += codec.feed(os.read(fd, 65536))
                except BlockingIOError:
                    pass
            assert any(m.get_type() == "HEARTBEAT" and m.autopilot == mav.MAV_AUTOPILOT_PX4 for m in got)
            os.write(fd, codec.encode(codec.mav.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM,
                                                                     0, 1, 0, 0, 0, 0, 0, 0)))
            end = time.monotonic() + 3.0
            ack = None
            while time.monotonic() < end and ack is None:
                await asyncio.sleep(0.05)
                try:
                    ack = next((m for m in codec.feed(os.read(fd, 65536)) if m.get_type() == "COMMAND_ACK"), None)
                except BlockingIOError:
                    pass
            assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
            os.close(fd)
        finally:
            await srv.aclose()
            peer.close()


def _mavutil_flight(port: int) -> dict:
    """pymavlink's mavutil as a second third-party client: the MAVSDK test's flight, blocking API."""
    from pymavlink import mavutil

    res: dict = {}
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        hb = m.wait_heartbeat(timeout=5)
        res["sysid"], res["mode0"] = hb.get_srcSystem(), m.flightmode

        def pump(duration_s: float, sp: tuple[float, float, float] | None = None) -> None:
            end = time.monotonic() + duration_s
            next_sp = 0.0
            while time.monotonic() < end:
                if sp is not None and time.monotonic() >= next_sp:
                    next_sp = time.monotonic() + 0.05
                    m.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_BODY_NED, VEL_YAWRATE_MASK,
                                                             0, 0, 0, *sp, 0, 0, 0, 0, 0)
                m.recv_match(blocking=True, timeout=0.01)

        def command(cmd: int, *p: float) -> int:
            q = list(p) + [0.0] * (7 - len(p))
            m.mav.command_long_send(1, 1, cmd, 0, *q)
            end = time.monotonic() + 3.0
            while time.monotonic() < end:
                a = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
                if a is not None and a.command == cmd and a.result != mav.MAV_RESULT_IN_PROGRESS:
                    return a.result
            return -1

        m.param_set_send("COM_OF_LOSS_T", 3.0)  # slack for a Python client thread at 4x speed
        pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=2)
        res["param"] = (pv.param_id, pv.param_value) if pv else None
        pump(0.3)
        res["saw"] = sorted(k for k in ("ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
                                        "EXTENDED_SYS_STATE") if k in m.messages)
        pump(0.3, (0, 0, -1.0))
        res["offboard"] = command(mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)
        res["arm"] = command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        pump(0.6, (0, 0, -1.0))
        z1 = m.messages["LOCAL_POSITION_NED"]
        pump(0.6, (1.0, 0, 0))
        pump(0.2, (0, 0, 0))
        z2 = m.messages["LOCAL_POSITION_NED"]
        res["climb_m"] = -z1.z
        res["moved_ned"] = (z2.x - z1.x, z2.y - z1.y)
        res["heading"] = m.messages["ATTITUDE"].yaw
        res["mode_flying"] = m.flightmode
        res["grab"] = command(mav.MAV_CMD_DO_GRIPPER, 1, mav.GRIPPER_ACTION_GRAB)
        res["release"] = command(mav.MAV_CMD_DO_GRIPPER, 1, mav.GRIPPER_ACTION_RELEASE)
        res["land"] = command(mav.MAV_CMD_NAV_LAND, 0, 0, 0, NAN)
        end = time.monotonic() + 15.0
        res["disarmed"] = False
        while time.monotonic() < end:
            hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            # The gripper's own HEARTBEAT (MAV_TYPE_GRIPPER, base_mode 0) is not the vehicle's: mavutil's
            # probably_vehicle_heartbeat() ignores MAV_AUTOPILOT_INVALID, and so does this loop.
            if hb is not None and hb.autopilot == mav.MAV_AUTOPILOT_INVALID:
                res["other_components"] = res.get("other_components", set()) | {(hb.get_srcComponent(), hb.type)}
                continue
            if hb is not None and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED:
                res["disarmed"] = True
                break
        res["vehicle_type"] = m.mav_type
        ext = m.messages.get("EXTENDED_SYS_STATE")
        res["landed_state"] = ext.landed_state if ext else None
    finally:
        m.close()
    return res


class TestMavutilClient:
    @pytest.mark.slow
    @pytest.mark.parametrize("preset", ["ideal", "px4"])
    async def test_that_mavutil_flies_offboard_grabs_releases_lands_and_disarms(self, preset: str) -> None:
        from hil_sim.config.realism import RealismConfig

        peer = Peer()
        port = peer.port
        peer.close()
        ap = AutopilotConfig(params={"PD_GRIPPER_TO": 1.0})
        cfg = SimConfig(vehicle=VehicleParams(start_yaw_rad=-0.5), realism=RealismConfig(preset=preset))  # type: ignore[arg-type]
        async with SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], speed=4.0, camera_port=None, autopilot=ap) as srv:
            res = await asyncio.to_thread(_mavutil_flight, port)
            truth = srv.sim.truth()
        assert res["sysid"] == 1 and res["mode0"] == "LOITER"
        assert res["param"][0] == "COM_OF_LOSS_T" and res["param"][1] == pytest.approx(3.0)
        assert res["saw"] == ["ATTITUDE", "EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"]
        assert res["offboard"] == 0 and res["arm"] == 0 and res["mode_flying"] == "OFFBOARD"
        assert res["climb_m"] > 1.0
        dn, de = res["moved_ned"]
        h = res["heading"]  # NED yaw = pi/2 - ENU yaw
        assert h == pytest.approx(math.pi / 2 + 0.5, abs=0.1)
        along = dn * math.cos(h) + de * math.sin(h)
        assert along > 1.0 and abs(-dn * math.sin(h) + de * math.cos(h)) < 0.3 * along
        assert res["grab"] == 0 and res["release"] == 0 and res["land"] == 0
        assert res["disarmed"] and res["landed_state"] == mav.MAV_LANDED_STATE_ON_GROUND
        # One vehicle: mavutil's vehicle state stays the hexarotor's; the gripper is a component beside it.
        assert res["vehicle_type"] == mav.MAV_TYPE_HEXAROTOR
        assert res["other_components"] == {(mav.MAV_COMP_ID_PERIPHERAL, mav.MAV_TYPE_GRIPPER)}
        assert not truth.armed and truth.position_m[2] < 0.3


class TestCli:
    async def test_that_python_m_hil_sim_prints_where_it_listens_and_serves(self) -> None:
        import signal
        import sys

        peer = Peer()
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "hil_sim", "--listen", f"udpout:127.0.0.1:{peer.port}", "--speed", "2",
            "--camera-port", "0", stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
        try:
            lines = []
            while not any("camera stream" in ln for ln in lines):
                line = await asyncio.wait_for(proc.stdout.readline(), 20)
                assert line, "simulator exited early"
                lines.append(line.decode())
            assert any(f"udpout:127.0.0.1:{peer.port}" in ln for ln in lines)
            hb = await run(peer.wait_for, lambda m: m.get_type() == "HEARTBEAT", 5.0)
            assert hb is not None and hb.autopilot == mav.MAV_AUTOPILOT_PX4
            proc.send_signal(signal.SIGINT)
            assert await asyncio.wait_for(proc.wait(), 10) == 0
        finally:
            if proc.returncode is None:
                proc.kill()
                await proc.wait()
            peer.close()

    def test_that_a_bad_mission_file_exits_2_with_a_message(self, tmp_path, capsys) -> None:
        import argparse

        from hil_sim.server.cli import main

        bad = tmp_path / "bad.yaml"
        bad.write_text("version: 1\nsim: [not, a, mapping\n")
        rc = main(argparse.Namespace(mission=bad, listen=None, speed=None, lockstep=False, serial_pty=False))
        assert rc == 2
        assert "bad.yaml" in capsys.readouterr().err


class TestCameraStreamInLockstep:
    async def test_that_frames_are_rendered_only_while_asked_and_counted_in_the_echo(self) -> None:
        from gcs.perception.config import CameraConfig
        from gcs.perception.sources import SimCameraSource

        cfg = SimConfig(camera=CameraConfig(width_px=80, height_px=60, rate_hz=10.0))
        peer = Peer()
        srv = SimServer(cfg, listen=[f"udpout:127.0.0.1:{peer.port}"], lockstep=True, camera_port=0)
        await srv.start()
        cam = SimCameraSource(port=srv.camera.port)
        try:
            assert await run(peer.wait_for, lambda m: m.get_type() == "HEARTBEAT", 5.0)
            await run(peer.step, 0.5)
            assert srv.camera_frames == 0  # nobody asked: nothing rendered
            await cam.start()
            for _ in range(100):
                if srv.camera.wants_frames():
                    break
                await asyncio.sleep(0.01)
            msgs = await run(peer.step, 1.0)
            echo = [m for m in msgs if m.get_type() == "UG_SIM_LOCKSTEP"][-1]
            assert echo.time_usec == 1_500_000 and echo.camera_frames == srv.camera_frames
            assert 9 <= echo.camera_frames <= 11  # 10 Hz for one vehicle second
            frames = [await asyncio.wait_for(cam.read_frame(), 5) for _ in range(echo.camera_frames)]
            ts = [f.t_us for f in frames]
            assert ts == sorted(ts) and 500_000 <= ts[0] and ts[-1] <= 1_500_000
            await cam.stop()
            for _ in range(100):
                if not srv.camera.wants_frames():
                    break
                await asyncio.sleep(0.01)
            n = srv.camera_frames
            await run(peer.step, 0.5)
            assert srv.camera_frames == n
        finally:
            await cam.aclose()
            await srv.aclose()
            peer.close()


class TestTcpLink:
    async def test_that_a_tcpin_listen_url_serves_mavlink_over_tcp(self) -> None:
        srv = SimServer(listen=["tcpin:127.0.0.1:0"], camera_port=None, speed=4.0)
        await srv.start()
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", srv.udp_port(0))
            codec = MavCodec(255, 190)
            got: list[Any] = []
            async with asyncio.timeout(5):
                while not any(m.get_type() == "HEARTBEAT" for m in got):
                    got += codec.feed(await reader.read(4096))
            writer.write(codec.encode(codec.mav.command_long_encode(1, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)))
            await writer.drain()
            async with asyncio.timeout(5):
                ack = None
                while ack is None:
                    ack = next((m for m in codec.feed(await reader.read(4096)) if m.get_type() == "COMMAND_ACK"), None)
            assert ack.command == 31337 and ack.result == mav.MAV_RESULT_UNSUPPORTED
            writer.close()
        finally:
            await srv.aclose()


class TestAttitudeThrustAndCommandInt:
    async def test_that_attitude_thrust_setpoints_hover_at_mpc_thr_hover_and_climb_above_it(self) -> None:
        from aerocommon.frames import quat_enu_flu_to_ned_frd, quat_from_yaw

        async with lockstep_sim() as (srv, p):
            await run(takeoff_offboard, p, 2.0)
            await run(p.step, 1.0, lambda q: q.velocity_body(0, 0, 0))  # settle
            p.send(p.mav.param_request_read_encode(1, 1, b"MPC_THR_HOVER", -1))
            param = (await run(p.wait_for, lambda m: m.get_type() == "PARAM_VALUE")).param_value
            hte = srv.autopilot.realism.hte
            # The parameter stays the file's (PX4 keeps its hover-thrust estimate on uORB); the estimate flies.
            hover = hte.hover_thrust if hte is not None else param
            assert param == pytest.approx(float(srv.sim.config.flight_stack.hover_thrust or param))
            q_ned = [float(c) for c in quat_enu_flu_to_ned_frd(quat_from_yaw(srv.autopilot.snapshot.yaw_enu_rad))]

            def att(thrust: float) -> Callable[[Peer], None]:
                return lambda q: q.send(q.mav.set_attitude_target_encode(0, 1, 1, 0b0000_0111, q_ned, 0, 0, 0, thrust))

            z0 = srv.sim.truth().position_m[2]
            await run(p.step, 1.0, att(hover))
            vz_hover = srv.sim.truth().velocity_m_s[2]
            z1 = srv.sim.truth().position_m[2]
            await run(p.step, 1.0, att(min(1.0, hover + 0.15)))
            vz_climb = srv.sim.truth().velocity_m_s[2]
            assert srv.autopilot.commander.mode is Px4Mode.OFFBOARD
        assert abs(vz_hover) < 0.3 and abs(z1 - z0) < 0.3
        assert vz_climb > 0.8  # 0.15 above hover: ~+2.9 m/s^2 for a second

    async def test_that_command_int_takeoff_works_like_command_long(self) -> None:
        async with lockstep_sim() as (srv, p):
            assert (await run(p.command, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
            p.send(p.mav.command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_TAKEOFF, 0, 0,
                                            0, 0, 0, NAN, 0, 0, 300.0 + 0.066 + 1.5))  # AMSL altitude
            ack = await run(p.wait_for, lambda m: m.get_type() == "COMMAND_ACK" and m.command == 22, 2.0)
            assert ack.result == mav.MAV_RESULT_ACCEPTED
            await run(p.step, 4.0)
            assert srv.sim.truth().position_m[2] == pytest.approx(0.066 + 1.5, abs=0.15)
