"""The IO half of preflight: ask the vehicle what the planner's preflight rules judge.

`VehiclePreflight.run` finds the autopilot (its first HEARTBEAT, or `--target-system`), reads the
parameters the profile's preflight needs, sets the pose telemetry rates, waits for TIMESYNC and the
camera's first frame, reads the vehicle's failsafe/RC/estimator/battery facts and a telemetry radio's
RADIO_STATUS (`gcs.flight.preflight`),
anchors the mission frame on a 1 s mean of the local position, prints and logs it all
(LOG_DIR/preflight.json). It returns the `PreflightReport` for the runner and the problems that
refuse the flight; the runner's `preflight` rules decide (`gcs.planner.runner`). A dry run
(`--no-grasp`) says that it requires no gripper; the runner then looks for none.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from gcs.autopilot import AutopilotProfile
from gcs.flight.camera import FlightCamera
from gcs.flight.lockstep import FlightClock
from gcs.flight.preflight import VEHICLE_PARAM_KEYS, VehicleFacts, anchor_offset, check_radio, check_vehicle
from gcs.link import LinkError
from gcs.link.radio import RadioWatch, setpoint_frame_bytes
from gcs.mission.schema import Mission
from gcs.planner.observation import PreflightReport
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import dialect

__all__ = ["PreflightOutcome", "VehiclePreflight"]

log = logging.getLogger(__name__)

_ANCHOR_SAMPLES = 20  # local positions averaged (one per 50 ms) to anchor the mission frame
# ATTITUDE_QUATERNION at 100 Hz says what ATTITUDE does; the GCS flies on local position
# (GLOBAL_POSITION_INT stays in the log at 5 Hz): fewer messages a tick, faster pose for the force loop
_RATES_HZ = ((dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100.0), (dialect.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 100.0),
             (dialect.MAVLINK_MSG_ID_ATTITUDE, 0.0), (dialect.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5.0))


@dataclass(frozen=True, slots=True)
class PreflightOutcome:
    """What the vehicle said: the runner's report, the problems that refuse the flight, the time [s]."""

    report: PreflightReport
    problems: list[str]
    t_s: float


class VehiclePreflight:
    """The preflight queries of one flight (see the module doc)."""

    def __init__(self, vehicle: Vehicle, clock: FlightClock, camera: FlightCamera, mission: Mission,
                 profile: AutopilotProfile, facts: VehicleFacts, log_dir: Path, *, embedded: bool,
                 target_system: int | None, dry_run: bool = False, radio: RadioWatch | None = None) -> None:
        self.vehicle, self.clock, self.camera = vehicle, clock, camera
        self.m, self.profile, self.facts, self.log_dir = mission, profile, facts, log_dir
        self.embedded, self.target_system, self.dry_run = embedded, target_system, dry_run
        self.radio = radio

    async def run(self) -> PreflightOutcome | None:
        """Link, parameters, telemetry rates, camera, vehicle checks. None when the link never came up."""
        vehicle, clock = self.vehicle, self.clock
        lockstep = clock.lockstep is not None
        if lockstep:
            await clock.advance(0.05)
        try:  # the autopilot: the first HEARTBEAT with an autopilot type, or --target-system
            sysid, compid = await clock.while_advancing(vehicle.discover(timeout_s=10.0,
                                                                         target_system=self.target_system))
        except LinkError:
            return None
        log.info("flying system %d component %d", sysid, compid)
        params: dict[str, float] = {}
        for name in (self.profile.param_name(k) for k in self.profile.preflight_params):
            with contextlib.suppress(LinkError):
                params[name] = float((await clock.while_advancing(vehicle.get_param(name))).value)
        for msg_id, hz in _RATES_HZ:
            with contextlib.suppress(Exception):  # best effort: faster pose telemetry for the force loop
                await clock.while_advancing(vehicle.set_message_rate(msg_id, hz))
        camera_ok = await self.camera.preflight(clock.advance if lockstep else None, vehicle.state.t_s,
                                                embedded=self.embedded)
        if lockstep:
            await clock.advance(vehicle.state.t_s + 0.05)
        problems = await self._check_vehicle(params)
        state = vehicle.state
        report = PreflightReport(link_ok=state.heartbeats > 0, params=params, gripper_state=int(state.gripper.state)
                                 if math.isfinite(state.gripper.t_s) else -1, camera_ok=camera_ok,
                                 gripper=vehicle.tracker.gripper_watch.describe())
        return PreflightOutcome(report, problems, state.t_s)

    async def _check_vehicle(self, params: dict[str, float]) -> list[str]:
        """Read the vehicle (failsafe actions, RC, estimator, battery), anchor the mission frame; print
        and log it all (LOG_DIR/preflight.json); return the problems that refuse the flight."""
        vehicle, clock, facts = self.vehicle, self.clock, self.facts
        for key in VEHICLE_PARAM_KEYS:
            with contextlib.suppress(LinkError, KeyError):
                name = self.profile.param_name(key)
                params[name] = float((await clock.while_advancing(vehicle.get_param(name))).value)
        await clock.wait_vehicle(lambda: "SYS_STATUS" in facts.types or "ESTIMATOR_STATUS" in facts.types, 2.0)
        if self.m.frame.origin != "home":  # geodetic: the autopilot's origin is needed
            await clock.wait_vehicle(lambda: vehicle.state.gps_origin is not None, 3.0)
        problems, lines = check_vehicle(facts, params, self.profile, datalink_action_required=not self.embedded,
                                        obstacle_margin_m=self.m.mpc.repulsion.margin_m if self.m.obstacles else None)
        if self.radio is not None:  # a telemetry radio: its numbers, and overruns already refuse
            setpoint_b_s = setpoint_frame_bytes(signed=vehicle.conn.codec.signing) * self.m.vehicle.control_rate_hz
            radio_problems, radio_lines = check_radio(self.radio, setpoint_b_s)
            problems += radio_problems
            lines += radio_lines
        if self.dry_run:
            lines.append("dry run: no gripper required (--no-grasp: no gripper command is sent)")
        anchor = anchor_offset(self.m, await self._local_mean(), vehicle.state.gps_origin)
        if anchor.line:
            lines.append(anchor.line)
        if anchor.problem is not None:
            problems.append(anchor.problem)
        elif anchor.offset_enu_m is not None:
            vehicle.tracker.anchor(anchor.offset_enu_m)  # the one ENU boundary: from now on mission frame
        for line in lines:
            print(f"preflight: {line}", file=sys.stderr)
        for problem in problems:
            print(f"preflight REFUSED: {problem}", file=sys.stderr)
        record = {"target": [vehicle.target.system_id, vehicle.target.component_id],
                  "params": params, "facts": facts.as_dict(), "frame_offset_enu_m": anchor.offset_enu_m,
                  "gps_origin": vehicle.state.gps_origin, "lines": lines, "problems": problems}
        (self.log_dir / "preflight.json").write_text(json.dumps(record, indent=2, default=str) + "\n", encoding="utf-8")
        return problems

    async def _local_mean(self) -> tuple[float, float, float]:
        """The local position averaged over `_ANCHOR_SAMPLES` new samples (PX4's estimate is noisy per
        sample, EKF2: ~2 cm), or the newest one when fewer came within 2 s."""
        vehicle = self.vehicle
        samples: list[tuple[float, float, float]] = []
        sample_t = -math.inf

        def sampled() -> bool:
            nonlocal sample_t
            p = vehicle.state.local_position_enu_m
            if all(math.isfinite(float(c)) for c in p) and (not samples or vehicle.state.t_s > sample_t):
                samples.append((float(p[0]), float(p[1]), float(p[2])))
                sample_t = vehicle.state.t_s
            return len(samples) >= _ANCHOR_SAMPLES

        await self.clock.wait_vehicle(sampled, 2.0)
        if not samples:
            p0 = vehicle.state.local_position_enu_m
            return float(p0[0]), float(p0[1]), float(p0[2])
        x, y, z = (sum(c) / len(samples) for c in zip(*samples, strict=True))
        return x, y, z
