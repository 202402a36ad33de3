"""The vehicle proxy: telemetry in ENU, commands with ack/retry, offboard setpoint streams.

``Vehicle`` sits on a running :class:`~gcs.link.MavConnection`. It keeps the
:class:`~gcs.vehicle.state.VehicleState` current from telemetry (sans-IO tracker fed by a
connection listener) and offers the commands a mission needs, each a COMMAND_LONG that
waits for its COMMAND_ACK with a time-out and retries (see :mod:`gcs.link.commands`).

Setpoints are given in ENU/FLU and converted to the autopilot's NED/FRD at this boundary
(:mod:`gcs.link.setpoints`). Setting one refreshes a streamer that re-sends the latest
setpoint at ``setpoint_rate_hz``; if the core stops refreshing for ``deadman_s`` the
stream stops, so the autopilot's own offboard-loss failsafe acts (client-side dead-man).
What is autopilot-specific (mode encoding, setpoint-rate rule) comes from an
:class:`~gcs.autopilot.AutopilotProfile` (default PX4).

Usage::

    async with await MavConnection.open("udpin://0.0.0.0:14540") as conn:
        vehicle = Vehicle(conn)
        await vehicle.wait_connected(timeout_s=10)
        await vehicle.arm()
        vehicle.set_velocity_enu([0, 0, 0.5])        # streaming starts
        await vehicle.set_mode(FlightMode.EXTERNAL)   # PX4: OFFBOARD
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

from numpy.typing import ArrayLike

from aerocommon.types import Vec3
from gcs.autopilot import PX4, AutopilotProfile, FlightMode
from gcs.link.commands import NAN, send_command_long
from gcs.link.connection import MavConnection
from gcs.link.errors import CommandRejected, LinkTimeout, ParamError
from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_body_msg, velocity_enu_msg
from gcs.link.streamer import SetpointStreamer
from gcs.vehicle.plausibility import param_reject_reason
from gcs.vehicle.state import TELEMETRY_TYPES, GripperStatus, VehicleState, VehicleStateTracker
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["Vehicle", "ParamValue", "VehicleState", "GripperStatus", "FlightMode"]

_FORCE_ARM_MAGIC = 21196  # common.xml: param2 of ARM_DISARM that forces it past the autopilot's checks
_STARTED = (dialect.MAV_RESULT_ACCEPTED, dialect.MAV_RESULT_IN_PROGRESS)
_INT_TYPES = (dialect.MAV_PARAM_TYPE_INT8, dialect.MAV_PARAM_TYPE_UINT8, dialect.MAV_PARAM_TYPE_INT16,
              dialect.MAV_PARAM_TYPE_UINT16, dialect.MAV_PARAM_TYPE_INT32, dialect.MAV_PARAM_TYPE_UINT32)


@dataclass(frozen=True, slots=True)
class ParamValue:
    """A parameter as the vehicle reported it (ints decoded from PX4's bytewise encoding)."""

    name: str
    value: float | int
    param_type: int


def _encode_param(value: float | int, param_type: int) -> float:
    if param_type in _INT_TYPES:
        return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])  # PX4: int bits in the float
    return float(value)


def _decode_param(raw: float, param_type: int) -> float | int:
    if param_type in _INT_TYPES:
        return int(struct.unpack("<i", struct.pack("<f", raw))[0])
    return raw


class Vehicle:
    """Proxy for one autopilot over a running connection.

    Args:
        conn: a started :class:`MavConnection` (``async with`` it first).
        target_system, target_component: the autopilot (PX4: 1, 1).
        command_timeout_s: wait for each COMMAND_ACK [s] (0.5, as MAVSDK).
        command_retries: re-sends after the first attempt (3, as MAVSDK).
        in_progress_timeout_s: wait for the final ack after IN_PROGRESS [s] (3).
        setpoint_rate_hz: offboard setpoint re-send rate [Hz] (20).
        deadman_s: stop streaming when the core has not refreshed the setpoint for this long [s] (0.5).
        profile: the autopilot family (mode encoding, setpoint rules); default PX4.
        gripper_component: the gripper's component id (None: found by its HEARTBEAT, else the autopilot's).

    Raises:
        ValueError: ``setpoint_rate_hz`` is not above the profile's minimum (external control would drop).
    """

    def __init__(self, conn: MavConnection, target_system: int = 1, target_component: int = 1, *,
                 command_timeout_s: float = 0.5, command_retries: int = 3, in_progress_timeout_s: float = 3.0,
                 setpoint_rate_hz: float = 20.0, deadman_s: float = 0.5, profile: AutopilotProfile = PX4,
                 gripper_component: int | None = None) -> None:
        if not setpoint_rate_hz > profile.setpoints.min_rate_hz:
            msg = (f"setpoint_rate_hz = {setpoint_rate_hz:g} Hz: {profile.name} needs a stream faster than "
                   f"{profile.setpoints.min_rate_hz:g} Hz to keep external control")
            raise ValueError(msg)
        self.conn = conn
        self.profile = profile
        self.target = Target(target_system, target_component)
        self.command_timeout_s = command_timeout_s
        self.command_retries = command_retries
        self.in_progress_timeout_s = in_progress_timeout_s
        self.tracker = VehicleStateTracker(target_system, target_component, profile, gripper_component)
        self.streamer = SetpointStreamer(conn, setpoint_rate_hz, deadman_s, on_trip=self._on_deadman)
        self.deadman_trips = 0
        self._changed = asyncio.Event()
        self._state_listeners: list[Callable[[VehicleState], None]] = []
        self._t0 = conn.now()
        self._remove = conn.add_listener(self._on_message, TELEMETRY_TYPES)
        self.autopilots: dict[tuple[int, int], MAVLinkMessage] = {}  # first HEARTBEAT of each autopilot seen
        self._remove_hb = conn.add_listener(self._on_heartbeat, ("HEARTBEAT",))

    # -- state --------------------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        return self.tracker.state

    def _on_message(self, msg: MAVLinkMessage) -> None:
        if self.tracker.handle(msg):
            self._changed.set()
            for cb in list(self._state_listeners):
                cb(self.tracker.state)

    def add_state_listener(self, callback: Callable[[VehicleState], None]) -> Callable[[], None]:
        """Call ``callback(state)`` after every state change; returns a remover."""
        self._state_listeners.append(callback)
        return lambda: self._state_listeners.remove(callback) if callback in self._state_listeners else None

    async def wait_until(self, predicate: Callable[[VehicleState], bool], timeout_s: float,
                         what: str = "condition") -> VehicleState:
        """Return the first state (current included) for which ``predicate`` holds.

        Raises:
            LinkTimeout: not within ``timeout_s`` (the message names ``what``).
        """
        try:
            async with self.conn.timeout(timeout_s):  # vehicle time in lockstep
                while not predicate(self.state):
                    self._changed.clear()
                    await self._changed.wait()
        except TimeoutError:
            msg = f"vehicle: {what} not reached within {timeout_s:g} s"
            raise LinkTimeout(msg) from None
        return self.state

    def _on_heartbeat(self, msg: MAVLinkMessage) -> None:
        # an autopilot: a HEARTBEAT with an autopilot type, not a GCS (QGC, another GCS, a camera)
        if isinstance(msg, dialect.MAVLink_heartbeat_message) and msg.autopilot != dialect.MAV_AUTOPILOT_INVALID and msg.type != dialect.MAV_TYPE_GCS:
            self.autopilots.setdefault((msg.get_srcSystem(), msg.get_srcComponent()), msg)

    def retarget(self, system_id: int, component_id: int) -> None:
        """Address `system_id/component_id` from now on: commands, setpoints, telemetry, link loss."""
        self.target = Target(system_id, component_id)
        self.tracker.system_id, self.tracker.component_id = system_id, component_id
        self.tracker.gripper_watch.autopilot_component = component_id
        self.conn.peer_system_id, self.conn.peer_component_id = system_id, component_id  # link loss: its heartbeat

    async def discover(self, timeout_s: float = 10.0, target_system: int | None = None) -> tuple[int, int]:
        """Wait for the autopilot and target it: the first HEARTBEAT with an autopilot type other than
        INVALID (or from `target_system`); returns its (system, component).

        Raises:
            LinkTimeout: no such HEARTBEAT within `timeout_s`.
        """
        deadline = self.conn.now() + timeout_s
        while True:
            found = [k for k in self.autopilots if target_system is None or k[0] == target_system]
            if found:
                sysid, compid = found[0]
                self.retarget(sysid, compid)
                self.tracker.handle(self.autopilots[found[0]])  # its heartbeat counts at once
                self._changed.set()
                return sysid, compid
            left = deadline - self.conn.now()
            if left <= 0:
                which = f"system {target_system}" if target_system is not None else "any autopilot"
                msg = f"no autopilot HEARTBEAT from {which} within {timeout_s:g} s"
                raise LinkTimeout(msg)
            with contextlib.suppress(LinkTimeout):
                await self.conn.wait_for("HEARTBEAT", None, min(left, 0.2))

    async def wait_connected(self, timeout_s: float = 10.0) -> VehicleState:
        """Wait for the autopilot's first HEARTBEAT."""
        return await self.wait_until(lambda s: s.heartbeats > 0, timeout_s, "autopilot heartbeat")

    def close(self) -> None:
        """Detach from the connection (the streamer stops sending)."""
        self._remove()
        self._remove_hb()
        self.streamer.stop()

    async def aclose(self) -> None:
        self._remove()
        self._remove_hb()
        await self.streamer.aclose()

    # -- commands -----------------------------------------------------------------------
    async def command(self, command: int, params: Sequence[float] = (), *, component: int | None = None,
                      in_progress_timeout_s: float | None = None) -> MAVLinkMessage:
        """Send a COMMAND_LONG to the autopilot; return its ACCEPTED ack (see send_command_long)."""
        return await send_command_long(
            self.conn, self.target.system_id, self.target.component_id if component is None else component,
            command, params, timeout_s=self.command_timeout_s, retries=self.command_retries,
            in_progress_timeout_s=self.in_progress_timeout_s if in_progress_timeout_s is None
            else in_progress_timeout_s)

    async def arm(self, *, force: bool = False) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM(1); ``force`` skips the autopilot's pre-arm checks."""
        await self.command(dialect.MAV_CMD_COMPONENT_ARM_DISARM, [1, _FORCE_ARM_MAGIC if force else 0])

    async def disarm(self, *, force: bool = False) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM(0); ``force`` allows an in-air disarm (kills the motors)."""
        await self.command(dialect.MAV_CMD_COMPONENT_ARM_DISARM, [0, _FORCE_ARM_MAGIC if force else 0])

    async def takeoff(self, altitude_amsl_m: float | None = None) -> None:
        """MAV_CMD_NAV_TAKEOFF (PX4: AUTO.TAKEOFF to MIS_TAKEOFF_ALT unless an AMSL altitude is given)."""
        alt = NAN if altitude_amsl_m is None else altitude_amsl_m
        await self.command(dialect.MAV_CMD_NAV_TAKEOFF, [NAN, 0, 0, NAN, NAN, NAN, alt])

    async def land(self) -> None:
        """MAV_CMD_NAV_LAND at the current position (PX4: AUTO.LAND)."""
        await self.command(dialect.MAV_CMD_NAV_LAND, [0, 0, 0, NAN, NAN, NAN, NAN])

    async def set_mode(self, mode: FlightMode | str) -> None:
        """MAV_CMD_DO_SET_MODE as the profile encodes it (EXTERNAL needs a live setpoint stream).

        ``mode`` is a :class:`FlightMode` or a name the profile parses (``"HOLD"``, PX4's ``"AUTO.LOITER"``).
        """
        params = self.profile.encode_mode(self.profile.parse_mode(mode), armed=self.state.armed)
        await self.command(dialect.MAV_CMD_DO_SET_MODE, params)

    async def hold(self) -> None:
        await self.set_mode(FlightMode.HOLD)

    async def set_message_rate(self, message_id: int, rate_hz: float | None) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``rate_hz`` > 0, 0 to stop, None for the default rate."""
        interval_us = 0.0 if rate_hz is None else (-1.0 if rate_hz == 0 else 1e6 / rate_hz)
        await self.command(dialect.MAV_CMD_SET_MESSAGE_INTERVAL, [message_id, interval_us, 0, 0, 0, 0, 0])

    async def request_message(self, message_id: int) -> None:
        """MAV_CMD_REQUEST_MESSAGE: the vehicle sends ``message_id`` once."""
        await self.command(dialect.MAV_CMD_REQUEST_MESSAGE, [message_id, 0, 0, 0, 0, 0, 0])

    # -- parameters ---------------------------------------------------------------------
    async def _param_exchange(
        self, name: str, build: Callable[[], MAVLinkMessage]
    ) -> dialect.MAVLink_param_value_message:
        def is_value(m: MAVLinkMessage) -> bool:
            return (isinstance(m, dialect.MAVLink_param_value_message)
                    and m.get_srcSystem() == self.target.system_id and m.param_id == name)

        for _ in range(self.command_retries + 1):
            self.conn.send(build())
            try:
                pv = await self.conn.wait_for("PARAM_VALUE", is_value, self.command_timeout_s)
                assert isinstance(pv, dialect.MAVLink_param_value_message)  # is_value checked it
            except LinkTimeout:
                continue
            bad = param_reject_reason(_decode_param(pv.param_value, pv.param_type))
            if bad is None:
                return pv
            # a NaN/inf parameter is never used (a timeout or a threshold from it would be meaningless)
            self.tracker.rejected["PARAM_VALUE"] = self.tracker.rejected.get("PARAM_VALUE", 0) + 1
            self.tracker.last_rejection = f"PARAM_VALUE {name}: {bad}"
        msg = f"parameter {name!r}: no valid PARAM_VALUE after {self.command_retries + 1} attempts"
        if self.tracker.last_rejection is not None and self.tracker.last_rejection.startswith(f"PARAM_VALUE {name}:"):
            msg += f" (last rejected: {self.tracker.last_rejection})"
        raise LinkTimeout(msg)

    async def get_param(self, name: str) -> ParamValue:
        """PARAM_REQUEST_READ by name. Raises LinkTimeout when the vehicle does not answer."""
        if not 0 < len(name) <= 16:
            msg = f"parameter names are 1..16 characters (got {name!r})"
            raise ValueError(msg)
        pv = await self._param_exchange(name, lambda: self.conn.mav.param_request_read_encode(
            self.target.system_id, self.target.component_id, name.encode("ascii"), -1))
        return ParamValue(name, _decode_param(pv.param_value, pv.param_type), pv.param_type)

    async def set_param(self, name: str, value: float | int, param_type: int | None = None) -> ParamValue:
        """PARAM_SET; ints go as INT32 (bytewise, as PX4), floats as REAL32 unless ``param_type`` says.

        Raises:
            ParamError: the echoed value differs (unknown or read-only parameter).
            LinkTimeout: no PARAM_VALUE.
        """
        if param_type is None:
            param_type = dialect.MAV_PARAM_TYPE_INT32 if isinstance(value, int) else dialect.MAV_PARAM_TYPE_REAL32
        raw = _encode_param(value, param_type)
        pv = await self._param_exchange(name, lambda: self.conn.mav.param_set_encode(
            self.target.system_id, self.target.component_id, name.encode("ascii"), raw, param_type))
        got = _decode_param(pv.param_value, pv.param_type)
        if not math.isclose(float(got), float(value), rel_tol=1e-6, abs_tol=1e-7):
            raise ParamError(name, value, got)
        return ParamValue(name, got, pv.param_type)

    # -- gripper ------------------------------------------------------------------------
    async def gripper(self, action: Literal["close", "open", "tare"], *,
                      via: Literal["ug", "do_gripper"] = "ug", timeout_s: float = 0.5,
                      in_progress_timeout_s: float = 15.0) -> None:
        """Close (jam/grasp), open (release) or tare the jamming gripper.

        Addressed to the gripper's component (:class:`~gcs.vehicle.gripper.GripperWatch`).
        ``via="ug"`` sends UG_GRIPPER_COMMAND and waits (retrying) until UG_GRIPPER_STATUS
        reports it as ``last_action``. ``via="do_gripper"`` sends the standard
        MAV_CMD_DO_GRIPPER (GRAB/RELEASE) and waits for the final ack (IN_PROGRESS first).
        """
        ug = {"close": dialect.UG_GRIPPER_ACTION_CLOSE, "open": dialect.UG_GRIPPER_ACTION_OPEN,
              "tare": dialect.UG_GRIPPER_ACTION_TARE}
        if action not in ug:
            msg = f"gripper action must be close, open or tare (got {action!r})"
            raise ValueError(msg)
        if via == "do_gripper":
            if action == "tare":
                msg = "MAV_CMD_DO_GRIPPER has no tare; use via='ug'"
                raise ValueError(msg)
            grab = dialect.GRIPPER_ACTION_GRAB if action == "close" else dialect.GRIPPER_ACTION_RELEASE
            await self.command(dialect.MAV_CMD_DO_GRIPPER, [1, grab], component=self.tracker.gripper_watch.component_id or 0,
                               in_progress_timeout_s=in_progress_timeout_s)
            return
        code, comp = ug[action], self.tracker.gripper_watch.target_component

        def done(m: MAVLinkMessage) -> bool:  # the gripper's status says it started, or its ack answers
            if m.get_srcSystem() != self.target.system_id or m.get_srcComponent() != comp:
                return False
            if isinstance(m, dialect.MAVLink_command_ack_message):
                return m.command == dialect.MAVLINK_MSG_ID_UG_GRIPPER_COMMAND
            return isinstance(m, dialect.MAVLink_ug_gripper_status_message) and m.last_action == code

        for _ in range(self.command_retries + 1):
            self.conn.send(self.conn.mav.ug_gripper_command_encode(self.target.system_id, comp, code))
            try:
                m = await self.conn.wait_for(("UG_GRIPPER_STATUS", "COMMAND_ACK"), done, timeout_s)
            except LinkTimeout:
                continue
            if isinstance(m, dialect.MAVLink_command_ack_message) and m.result not in _STARTED:
                name = dialect.enums["MAV_RESULT"][m.result].name if m.result in dialect.enums["MAV_RESULT"] \
                    else str(m.result)
                raise CommandRejected(m.command, "UG_GRIPPER_COMMAND", m.result, name)
            return
        msg = f"gripper {action}: no UG_GRIPPER_STATUS with last_action={code} after {self.command_retries + 1} tries"
        raise LinkTimeout(msg)

    # -- offboard setpoints ---------------------------------------------------------------
    def _time_boot_ms(self) -> int:
        return int((self.conn.now() - self._t0) * 1000)

    def set_velocity_body(self, vel_flu_m_s: ArrayLike, yaw_rate_rad_s: float = 0.0) -> None:
        """Stream a yaw-aligned body velocity (forward, left, up) [m/s] and yaw rate (CCW +) [rad/s]."""
        self.streamer.update(velocity_body_msg(self.conn.mav, self.target, self._time_boot_ms(),
                                               vel_flu_m_s, yaw_rate_rad_s))

    def set_velocity_enu(self, vel_enu_m_s: ArrayLike, yaw_rad: float | None = None,
                         yaw_rate_rad_s: float | None = None) -> None:
        """Stream a world velocity ENU [m/s] with a yaw (REP-103) [rad] or a yaw rate [rad/s]."""
        self.streamer.update(velocity_enu_msg(self.conn.mav, self.target, self._time_boot_ms(),
                                              vel_enu_m_s, yaw_rad, yaw_rate_rad_s))

    def set_attitude_thrust(self, q_enu_flu: ArrayLike, thrust: float,
                            body_rates_flu_rad_s: ArrayLike | None = None) -> None:
        """Stream an attitude (w, x, y, z; FLU -> ENU) and normalised collective thrust [0, 1]."""
        self.streamer.update(attitude_thrust_msg(self.conn.mav, self.target, self._time_boot_ms(),
                                                 q_enu_flu, thrust, body_rates_flu_rad_s))

    def stop_setpoints(self) -> None:
        """Stop streaming on purpose (switch the autopilot out of FlightMode.EXTERNAL first)."""
        self.streamer.stop()

    @property
    def streaming(self) -> bool:
        """Setpoints are going out (set, and the dead-man has not tripped)."""
        return self.streamer.stream.active

    def _on_deadman(self) -> None:
        self.deadman_trips += 1

    # -- the mission's per-tick setpoints (gcs.flight.executor): one message each, sent at once, no stream
    def send_velocity_setpoint(self, velocity_enu_m_s: Vec3, yaw_rate_rad_s: float) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED now: world ENU velocity [m/s] and yaw rate (CCW +) [rad/s],
        stamped with the vehicle time of the newest state (the control loop re-sends every tick)."""
        self.conn.send(velocity_enu_msg(self.conn.mav, self.target, int(self.state.t_s * 1000), velocity_enu_m_s,
                                        yaw_rate_rad_s=yaw_rate_rad_s))

    def send_attitude_setpoint(self, q_enu_flu: tuple[float, float, float, float], thrust: float) -> None:
        """One SET_ATTITUDE_TARGET now: attitude (w, x, y, z; FLU -> ENU) and normalised thrust in [0, 1],
        stamped with the vehicle time of the newest state."""
        self.conn.send(attitude_thrust_msg(self.conn.mav, self.target, int(self.state.t_s * 1000), q_enu_flu, thrust))
