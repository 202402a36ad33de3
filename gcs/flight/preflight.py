"""Preflight that reads the vehicle (sans-IO): frame anchoring, failsafe parameters, RC, estimator, battery.

Theory of operation
-------------------
`VehicleFacts` folds the telemetry preflight needs (SYS_STATUS, BATTERY_STATUS, RC_CHANNELS,
ESTIMATOR_STATUS) as it arrives; the IO layer (`gcs.flight.flight.Flight.preflight`) feeds it, reads the
profile's parameters, then calls `check_vehicle` (rules -> problems that refuse the flight, and the
lines it prints and logs; failsafe values are judged by the profile's `failsafe_action`, never by an
autopilot's codes) and `anchor_offset` (mission frame contract, DESIGN.md):
  origin: home      the body's local position at preflight maps to `home.position_m` (gripper on the
                    ground, so the body stands `vehicle.rest_height_m` above it on its squashed
                    membrane): offset = home - local.
  origin: geodetic  the autopilot's GPS_GLOBAL_ORIGIN, placed in the mission frame by PX4's map
                    projection around the mission's origin (`aerocommon.geo`), is the offset; the
                    vehicle must then be within `home.tolerance_m` of home in xy, or preflight refuses.
The offset goes to `VehicleStateTracker.anchor`, the one ENU boundary; nothing else shifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from aerocommon.geo import map_projection_project
from aerocommon.types import Vec3
from gcs.autopilot import AutopilotProfile, FailsafeAction, ParamKey
from gcs.link.radio import RADIO_ADVICE, SIK_57600_B_S, RadioWatch
from gcs.mission.schema import GeodeticOrigin, Mission
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["FACT_TYPES", "VEHICLE_PARAM_KEYS", "Anchor", "VehicleFacts", "anchor_offset", "check_radio",
           "check_vehicle"]

# read besides the profile's `preflight_params` (which the mission runner checks itself)
VEHICLE_PARAM_KEYS = (ParamKey.OFFBOARD_LOSS_ACTION, ParamKey.DATALINK_LOSS_ACTION, ParamKey.RC_LOSS_ACTION)
FACT_TYPES = ("SYS_STATUS", "BATTERY_STATUS", "RC_CHANNELS", "ESTIMATOR_STATUS", "GPS_RAW_INT")
MIN_BATTERY_PCT = 30.0  # refuse below: a grasp mission needs hover time for retries and the return
_ESTIMATOR_NEEDED = (dialect.ESTIMATOR_ATTITUDE | dialect.ESTIMATOR_VELOCITY_HORIZ | dialect.ESTIMATOR_VELOCITY_VERT
                     | dialect.ESTIMATOR_POS_HORIZ_REL | dialect.ESTIMATOR_POS_VERT_ABS)
_ESTIMATOR_BAD = dialect.ESTIMATOR_GPS_GLITCH | dialect.ESTIMATOR_ACCEL_ERROR
_SYS_NEEDED = dialect.MAV_SYS_STATUS_SENSOR_3D_GYRO | dialect.MAV_SYS_STATUS_SENSOR_3D_ACCEL


@dataclass(slots=True)
class VehicleFacts:
    """What preflight learned from telemetry (None: never received)."""

    battery_pct: float | None = None
    battery_v: float | None = None
    sensors_present: int | None = None
    sensors_health: int | None = None
    estimator_flags: int | None = None
    rc_channels: int | None = None  # RC_CHANNELS.chancount (0: no receiver)
    rc_rssi: int | None = None
    pos_horiz_accuracy_m: float | None = None  # ESTIMATOR_STATUS: the estimate's 1-sigma horizontal error [m]
    gps_h_acc_m: float | None = None  # GPS_RAW_INT.h_acc: the receiver's horizontal accuracy [m]
    types: set[str] = field(default_factory=set)

    def handle(self, msg: MAVLinkMessage) -> None:
        """Fold one received message (the types in `FACT_TYPES`; others are only noted as seen)."""
        self.types.add(msg.get_type())
        match msg:
            case dialect.MAVLink_sys_status_message():
                self.sensors_present = msg.onboard_control_sensors_present
                self.sensors_health = msg.onboard_control_sensors_health
                if msg.battery_remaining >= 0:
                    self.battery_pct = float(msg.battery_remaining)
                if msg.voltage_battery not in (0, 65535):
                    self.battery_v = msg.voltage_battery * 1e-3
            case dialect.MAVLink_battery_status_message() if msg.battery_remaining >= 0:
                self.battery_pct = float(msg.battery_remaining)
            case dialect.MAVLink_rc_channels_message():
                self.rc_channels, self.rc_rssi = int(msg.chancount), int(msg.rssi)
            case dialect.MAVLink_estimator_status_message():
                self.estimator_flags = int(msg.flags)
                acc = float(msg.pos_horiz_accuracy)
                self.pos_horiz_accuracy_m = acc if math.isfinite(acc) and acc > 0.0 else None
            case dialect.MAVLink_gps_raw_int_message() if int(getattr(msg, "h_acc", 0) or 0) > 0:
                self.gps_h_acc_m = int(msg.h_acc) * 1e-3

    @property
    def rc_present(self) -> bool | None:
        """An RC receiver with channels (RC_CHANNELS) or reported by SYS_STATUS; None if neither says."""
        if self.rc_channels is not None:
            return self.rc_channels > 0
        if self.sensors_present is not None:
            bit = dialect.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            return bool(self.sensors_present & bit and (self.sensors_health or 0) & bit)
        return None

    def as_dict(self) -> dict[str, Any]:
        return {"battery_pct": self.battery_pct, "battery_v": self.battery_v, "rc_present": self.rc_present,
                "estimator_flags": self.estimator_flags, "pos_horiz_accuracy_m": self.pos_horiz_accuracy_m,
                "gps_h_acc_m": self.gps_h_acc_m, "sensors_present": self.sensors_present,
                "sensors_health": self.sensors_health, "messages": sorted(self.types)}


def check_vehicle(facts: VehicleFacts, params: dict[str, float], profile: AutopilotProfile, *,
                  datalink_action_required: bool = True,
                  obstacle_margin_m: float | None = None) -> tuple[list[str], list[str]]:
    """(problems that refuse the flight, lines to print and log).

    The failsafe parameters are judged by what `profile` says they do (`FailsafeAction`), and printed
    with the autopilot's own names and values. `datalink_action_required`: a disabled data-link-loss
    action refuses (a vehicle over `--connect`); the embedded simulator, whose parameters the mission
    cannot set, only gets a warning line. `obstacle_margin_m`: the clearance the mission keeps beyond
    the hull (None: no obstacles); an estimate whose 95 % horizontal error exceeds it refuses.
    """
    problems: list[str] = []
    lines: list[str] = []
    failsafes = _Failsafes(profile, params, problems, lines)
    failsafes.datalink(datalink_action_required)
    rc = facts.rc_present
    lines.append(f"RC receiver: {'present' if rc else 'absent' if rc is False else 'unknown'}")
    failsafes.offboard(rc)
    failsafes.rc_loss()
    _check_estimator(facts, problems, lines)
    _check_accuracy(facts, obstacle_margin_m, problems, lines)
    if facts.battery_pct is None:
        lines.append("battery: unknown")
    else:
        volts = f", {facts.battery_v:.2f} V" if facts.battery_v is not None else ""
        lines.append(f"battery: {facts.battery_pct:.0f} %{volts}")
        if facts.battery_pct < MIN_BATTERY_PCT:
            problems.append(f"battery at {facts.battery_pct:.0f} %, below {MIN_BATTERY_PCT:.0f} %")
    return problems, lines


def check_radio(radio: RadioWatch, setpoint_b_s: float) -> tuple[list[str], list[str]]:
    """(problems, lines) of a telemetry radio on the link (its RADIO_STATUS; nothing without one).

    Printed: the radio's numbers and what the flight's setpoints alone will send (`setpoint_b_s`),
    with a warning when that is more than a 57600-baud SiK radio carries (its baud is not on the wire,
    so a warning only). Refused: the radio already reports overruns before take-off
    (`RadioWatch.evidence`, whatever our own uplink).
    """
    r = radio.latest
    if r is None:
        return [], []
    lines = [f"telemetry radio ({r.source}): {r.describe()}; the flight will send ~{setpoint_b_s / 1000:.1f} kB/s "
             "of setpoints"]
    if setpoint_b_s > 0.8 * SIK_57600_B_S:
        lines.append(f"warning: ~{setpoint_b_s / 1000:.1f} kB/s is more than a slow radio carries; {RADIO_ADVICE}. "
                     "A saturated radio ends the flight (link_lost) within seconds of take-off")
    reason = radio.evidence()
    return ([f"{reason} (before take-off)"] if reason is not None else []), lines


@dataclass(slots=True)
class _Failsafes:
    """The failsafe parameters' rules, reading values by the profile's names and meanings."""

    profile: AutopilotProfile
    params: dict[str, float]
    problems: list[str]
    lines: list[str]

    def _read(self, key: ParamKey) -> tuple[str, float | None, FailsafeAction]:
        try:
            name = self.profile.param_name(key)
        except KeyError:
            return key.value, None, FailsafeAction.UNKNOWN
        value = self.params.get(name)
        if value is None:
            return name, None, FailsafeAction.UNKNOWN
        try:
            return name, value, self.profile.failsafe_action(key, value)
        except KeyError:
            return name, value, FailsafeAction.UNKNOWN

    def _advice(self, key: ParamKey, *actions: FailsafeAction) -> str:
        """``hold (5) or land (4)``: the actions, with the values that select them."""
        named = []
        for a in actions:
            code = self.profile.failsafe_value(key, a)
            named.append(f"{a} ({code:g})" if code is not None else f"{a}")
        return " or ".join(named)

    def datalink(self, required: bool) -> None:
        name, value, action = self._read(ParamKey.DATALINK_LOSS_ACTION)
        if value is None:
            self.lines.append(f"{name}: not readable (data-link-loss action unknown)")
            return
        self.lines.append(f"{name} = {value:g} ({action})")
        if action is FailsafeAction.DISABLED and required:
            self.problems.append(f"{name} = {value:g}: the data-link-loss failsafe is disabled; set it to hold, "
                                 "return or land")
        elif action is FailsafeAction.DISABLED:
            self.lines.append(f"warning: {name} = {value:g} (data-link-loss failsafe disabled); a vehicle would "
                              "be refused")
        elif action.drops_vehicle:
            self.problems.append(f"{name} = {value:g} ({action}): a link loss would drop the vehicle")

    def offboard(self, rc: bool | None) -> None:
        key = ParamKey.OFFBOARD_LOSS_ACTION
        name, value, action = self._read(key)
        if value is None:
            self.lines.append(f"{name}: not readable (offboard-loss action unknown)")
            return
        self.lines.append(f"{name} = {value:g} ({action})")
        if action.drops_vehicle:
            self.problems.append(f"{name} = {value:g} ({action}): losing the GCS's setpoints would drop the "
                                 f"vehicle; use {self._advice(key, FailsafeAction.HOLD, FailsafeAction.LAND)}")
        elif action.needs_rc and rc is False:
            self.lines.append(f"note: {name} = {value:g} needs RC; without it the autopilot uses its RC-loss action")

    def rc_loss(self) -> None:
        name, value, action = self._read(ParamKey.RC_LOSS_ACTION)
        self.lines.append(f"{name} = {value:g} ({action})" if value is not None else f"{name}: not readable")


def _check_estimator(facts: VehicleFacts, problems: list[str], lines: list[str]) -> None:
    if facts.estimator_flags is not None:
        f = facts.estimator_flags
        ok = (f & _ESTIMATOR_NEEDED) == _ESTIMATOR_NEEDED and not f & _ESTIMATOR_BAD
        lines.append(f"estimator (ESTIMATOR_STATUS): flags {f:#x} {'ok' if ok else 'NOT OK'}")
        if not ok:
            problems.append(f"estimator not healthy (ESTIMATOR_STATUS flags {f:#x}: needs attitude, velocity and "
                            "position, no GPS glitch or accelerometer error)")
    elif facts.sensors_health is not None and facts.sensors_present is not None:
        ok = (facts.sensors_health & _SYS_NEEDED) == _SYS_NEEDED
        lines.append(f"estimator (SYS_STATUS gyro/accel health): {'ok' if ok else 'NOT OK'}")
        if not ok:
            problems.append("estimator not healthy: SYS_STATUS reports the gyro or accelerometer unhealthy")
    else:
        problems.append("no estimator health: neither ESTIMATOR_STATUS nor SYS_STATUS arrived")


def _check_accuracy(facts: VehicleFacts, margin_m: float | None, problems: list[str], lines: list[str]) -> None:
    """The estimate must be good enough for the margins the mission keeps from its obstacles (issue 25)."""
    acc, src = facts.pos_horiz_accuracy_m, "ESTIMATOR_STATUS pos_horiz_accuracy"
    if acc is None:
        acc, src = facts.gps_h_acc_m, "GPS_RAW_INT h_acc"
    if acc is None:
        lines.append("estimate accuracy: unknown (no ESTIMATOR_STATUS accuracy, no GPS h_acc)")
        return
    lines.append(f"estimate accuracy: {acc:.2f} m horizontal, 1 sigma ({src})")
    if margin_m is not None and 2.0 * acc > margin_m:
        problems.append(f"the estimate's horizontal accuracy {acc:.2f} m ({src}, 1 sigma; 95 %: {2.0 * acc:.2f} m) "
                        f"exceeds the mission's obstacle margin {margin_m:.2f} m (mpc.repulsion.margin_m): the hull "
                        "could touch an obstacle on this estimate; fly with RTK or vision, or widen the margin")


@dataclass(frozen=True, slots=True)
class Anchor:
    """The mission frame's offset from the autopilot's local ENU frame, or why there is none."""

    offset_enu_m: Vec3 | None
    problem: str | None = None
    line: str = ""


def _tangent_enu(origin: GeodeticOrigin, lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    """(lat, lon, alt) in the mission frame around its geodetic origin, as PX4 projects (azimuthal equidistant)."""
    north, east = map_projection_project(origin.lat_deg, origin.lon_deg, lat_deg, lon_deg)
    return east, north, alt_m - origin.alt_m


def anchor_offset(m: Mission, local_body_enu_m: Vec3,
                  gps_origin: tuple[float, float, float] | None) -> Anchor:
    """The offset for `VehicleStateTracker.anchor` per `m.frame.origin` (see the module doc)."""
    hx, hy, hz = m.home.position_m
    lx, ly, lz = local_body_enu_m
    if not all(math.isfinite(v) for v in local_body_enu_m):
        return Anchor(None, f"no finite local position to anchor the mission frame (got {local_body_enu_m})")
    origin = m.frame.origin
    if origin == "home":
        off = (hx - lx, hy - ly, hz + m.vehicle.rest_height_m - lz)
        return Anchor(off, None, f"frame: origin home, local ({lx:.2f}, {ly:.2f}, {lz:.2f}) m -> home; "
                                 f"offset ({off[0]:.2f}, {off[1]:.2f}, {off[2]:.2f}) m")
    assert isinstance(origin, GeodeticOrigin)
    if gps_origin is None:
        return Anchor(None, "frame origin is geodetic but the autopilot sent no GPS_GLOBAL_ORIGIN")
    off = _tangent_enu(origin, *gps_origin)
    px, py = lx + off[0], ly + off[1]
    d = math.hypot(px - hx, py - hy)
    line = (f"frame: geodetic origin, autopilot origin at ({off[0]:.2f}, {off[1]:.2f}, {off[2]:.2f}) m; "
            f"vehicle at ({px:.2f}, {py:.2f}) m, {d:.2f} m from home")
    if d > m.home.tolerance_m:
        return Anchor(None, f"vehicle is {d:.2f} m from home {list(m.home.position_m[:2])} in xy "
                            f"(at [{px:.2f}, {py:.2f}]), more than home.tolerance_m = {m.home.tolerance_m:g} m", line)
    return Anchor(off, None, line)
