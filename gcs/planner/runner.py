"""The sans-IO mission core: observations in, setpoints and commands out, on vehicle time.

Theory of operation
-------------------
The safety supervisor (`supervisor.py`) drives it, in this order:
  `preflight(report, t_s)` once (link, the autopilot's offboard-loss timeout and hover thrust,
  gripper, camera), then per tick `perceive(frame)` for every camera frame that arrived and
  `step(obs)` with the newest telemetry; `handle(event)` takes what only the IO layer can see
  (LinkLost, CommandRejected, OperatorAbort).
`step` returns the commands of that tick: one setpoint (velocity in trajectory mode zeta = 0, level
attitude + thrust in force mode zeta = 1) plus any discrete commands (arm, mode, gripper, land);
`last_step` holds the rest of what it produced (the signal row, the MPC's prediction).
Every phase decision goes through the FSM (`fsm.py`); this module only computes *when* events happen.
Modes and parameters are the autopilot profile's neutral names (`gcs.autopilot`).

Where things are (paper Fig. 1 / Fig. 3):
  this module           inputs, the FSM wiring and phase entry, the `PHASE_HANDLERS` table (Phase ->
                        handler); the handlers get a `GraspContext` (context.py), never the runner.
  watch.py              yield to the pilot / the autopilot's failsafe, phase-group timeouts.
  phases/flight.py      takeoff, approach, transit, return, land, abort_land.
  phases/descend.py     descend (with phases/look_hover.py: the fresh camera fix); phases/grasp.py:
                        contact, close, lift (weigh), release; phases/force_mode.py their force tick;
                        phases/low_level_tick.py the low level after every handler.
  phases/dry_run.py     the dry run's approach and transit (`dry_run=True`, `aerograsp run --no-grasp`:
                        `DRY_RUN_HANDLERS` replace those two; no gripper is checked or commanded).
  guidance.py           via points, stand-off, funnel top, camera yaw, the MPC (8) and its hold.
  phase_state.py        the state groups (timers, counters, the look hover, the grasp attempt).
  signal_row.py         the signal-table row of a tick.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from aerocommon.types import Vec3
from gcs.autopilot import PX4, AutopilotProfile, FlightMode, ParamKey
from gcs.force import ForceController
from gcs.mission.schema import Mission
from gcs.mpc import TrajectoryMpc
from gcs.perception import CameraFrame, PerceptionPipeline
from gcs.planner import events as ev
from gcs.planner.build import mpc_config, mpc_obstacles, perception_config
from gcs.planner.capacity import make_probe
from gcs.planner.context import Controllers, GraspContext, Site
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.guidance import Guidance
from gcs.planner.observation import GRIPPER_OPEN, Observation, PreflightReport
from gcs.planner.phase_state import (
    CommandPacing,
    ControlMode,
    DescentState,
    DryRunState,
    GraspAttempt,
    PhaseTimers,
    Supervision,
)
from gcs.planner.phases import descend, grasp
from gcs.planner.phases import dry_run as dry
from gcs.planner.phases import flight as fp
from gcs.planner.phases.low_level_tick import low_level_tick
from gcs.planner.signal_row import signal_row
from gcs.planner.stats import RunStats
from gcs.planner.tick import MpcPrediction, PerceivedFrame
from gcs.planner.watch import watch

__all__ = ["DRY_RUN_HANDLERS", "PHASE_HANDLERS", "MissionRunner", "PhaseHandler", "StepRecord"]

log = logging.getLogger(__name__)
P = Phase
_LEG_STARTS = (P.APPROACH, P.TRANSIT, P.RETURN)
_GROUP_STARTS = {P.TAKEOFF, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND}
_TRAJECTORY_MODE = (P.APPROACH, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND)  # entry sets zeta = 0

PhaseHandler = Callable[[GraspContext, Observation, list[ev.Command]], None]
# every non-terminal phase has exactly one handler (tests/test_mission_runner.py checks the table)
PHASE_HANDLERS: dict[Phase, PhaseHandler] = {
    P.PREFLIGHT: fp.tick_preflight, P.TAKEOFF: fp.tick_takeoff, P.APPROACH: fp.tick_approach,
    P.DESCEND: descend.tick_descend, P.CONTACT: grasp.tick_contact, P.CLOSE: grasp.tick_close,
    P.LIFT: grasp.tick_lift, P.TRANSIT: fp.tick_transit, P.RELEASE: grasp.tick_release, P.RETURN: fp.tick_return,
    P.LAND: fp.tick_land, P.ABORT_LAND: fp.tick_abort_land,
}
# the dry run (`--no-grasp`): its approach ends in a look hover, its transit over the drop-off (fsm.py Rule 2)
DRY_RUN_HANDLERS: dict[Phase, PhaseHandler] = {P.APPROACH: dry.tick_approach, P.TRANSIT: dry.tick_transit}


def _gripper_problems(report: PreflightReport) -> list[str]:
    """The gripper must report, and report OPEN, before take-off."""
    if report.gripper_state < 0:  # silent at rest: refuse, naming it
        return [f"{report.gripper} is silent (no UG_GRIPPER_STATUS): take-off refused"]
    if report.gripper_state != GRIPPER_OPEN:
        return [f"{report.gripper} must report OPEN before take-off (state {report.gripper_state})"]
    return []


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What a `step` produced besides its commands."""

    row: dict[str, Any]  # the signal-table row (gcs.flightlog.signals.COLUMNS)
    mpc: MpcPrediction | None  # the MPC's prediction when it solved in this step
    perceived: Observation  # the observation perception got its pose from


class MissionRunner:
    """Flies one mission. Sans-IO: no sockets, no clocks; time comes with the observations.

    Args:
        mission: the validated mission.
        mpc: a ready TrajectoryMpc (compiling takes seconds; tests share one), or None to build it.
        profile: the autopilot family, for the names of the parameters preflight checks and the modes
            it commands (default PX4).
        dry_run: fly the route without the grasp (`phases/dry_run.py`): no gripper is required at
            preflight, none is ever commanded.
    """

    def __init__(self, mission: Mission, *, mpc: TrajectoryMpc | None = None, profile: AutopilotProfile = PX4,
                 dry_run: bool = False) -> None:
        self.mission = m = mission
        self.profile = profile
        self.dry_run = dry_run
        self.handlers = {**PHASE_HANDLERS, **DRY_RUN_HANDLERS} if dry_run else PHASE_HANDLERS
        self.fsm = MissionFsm(m.name)
        self.mpc = mpc if mpc is not None else TrajectoryMpc(mpc_config(m))
        px, py, pz = m.payload.position_m
        prior_centre_m = (px, py, pz - 0.5 * m.payload.size_m[1])
        self.perception = PerceptionPipeline(perception_config(m), prior_enu_m=prior_centre_m)
        self.guidance = Guidance(m, self.mpc, mpc_obstacles(m), prior_centre_m)
        self.stats = RunStats(dropoff_xy_m=m.dropoff.center_m, dropoff_radius_m=m.dropoff.radius_m,
                              nominal_force_n=m.grasp.nominal_force_n)
        self.controllers = Controllers(m)
        self.mode = ControlMode()
        self.descent = DescentState()
        self.supervision = Supervision()
        self.ctx = GraspContext(mission=m, fsm=self.fsm, fire=self.fire, guidance=self.guidance,
                                perception=self.perception, stats=self.stats, site=Site(m), pacing=CommandPacing(),
                                timers=PhaseTimers(), controllers=self.controllers, mode=self.mode,
                                descent=self.descent, grasp=GraspAttempt(),
                                dry_run=DryRunState() if dry_run else None)
        self.obs: Observation | None = None  # the newest observation stepped
        self.last_step: StepRecord | None = None
        self.last_detection_m: Vec3 | None = None  # the newest accepted detection (signal table)

    # ------------------------------------------------------------------------------------ inputs
    @property
    def phase(self) -> Phase:
        return self.fsm.phase

    @property
    def done(self) -> bool:
        return self.fsm.terminal

    @property
    def zeta(self) -> int:
        """The mode switch: 0 trajectory mode (MPC), 1 force mode."""
        return self.mode.zeta

    @zeta.setter
    def zeta(self, value: int) -> None:
        self.mode.zeta = value

    @property
    def fc(self) -> ForceController:
        """The force controller (exists once preflight passed)."""
        return self.controllers.fc

    @property
    def wants_frames(self) -> bool:
        """The camera should stream: the payload can be in view (preflight, the approach, the look hover
        beside it before the final descent), not while above it or after the grasp."""
        return self.phase in (P.PREFLIGHT, P.APPROACH) or (self.phase is P.DESCEND and self.descent.look is not None)

    def handle(self, event: ev.Event) -> None:
        """An event only the IO layer sees. Ignored once the mission is over (nothing to change)."""
        if self.fsm.terminal:
            return
        self.fire(event)

    def preflight(self, report: PreflightReport, t_s: float) -> None:
        """Apply the preflight rules; moves to takeoff or ends the mission with the reason."""
        problems = []
        if not report.link_ok:
            problems.append("no heartbeat from the autopilot")
        loss = report.offboard_loss_problem(self.profile, self.mission.vehicle.offboard_loss_timeout_s)
        if loss is not None:
            problems.append(loss)
        hover_name = self.profile.param_name(ParamKey.HOVER_THRUST)
        hover = report.params.get(hover_name)
        if hover is None or not 0.05 < hover < 0.95:
            problems.append(f"{hover_name} must be readable and in (0.05, 0.95) (got {hover})")
        if not self.dry_run:  # a dry run grasps nothing: no gripper is looked for
            problems.extend(_gripper_problems(report))
        if report.camera_ok is False:
            problems.append("camera stream delivered no frame")
        if problems or hover is None:
            self.fire(ev.PreflightFailed(t_s, "; ".join(problems)))
            return
        probe, notes = make_probe(self.mission, self.profile, report.params)
        self.controllers.start_force(float(hover), probe, notes, self.mission.vehicle.max_thrust_n)
        self.fire(ev.PreflightPassed(t_s))

    def perceive(self, frame: CameraFrame) -> PerceivedFrame:
        """Feed one camera frame (vehicle-time stamped): its detection records and the estimate after it."""
        records = self.perception.process(frame)
        for r in records:
            if r.accepted:
                self.last_detection_m = (r.x_m, r.y_m, r.z_m)
                if self.stats.first_detection_t_s is None:
                    self.stats.first_detection_t_s = r.t_s
        est = self.perception.estimate_enu_m
        return PerceivedFrame(frame, tuple(records), None if est is None else (float(est[0]), float(est[1]), float(est[2])),
                              self.perception.confirmed)

    # -------------------------------------------------------------------------------------- tick
    def step(self, obs: Observation) -> list[ev.Command]:
        """One planner tick at obs.t_s. Returns the commands to send now (empty once done)."""
        self.last_step = None
        self.obs = obs
        self.stats.mission_time_s = obs.t_s
        if self.fsm.terminal:
            return []
        self.perception.add_pose(obs.t_s, obs.position_m, obs.q_wxyz)
        self.perception.handle_timer(obs.t_s)
        self._update_clearance(obs)
        watch(self.ctx, self.supervision, obs)
        out: list[ev.Command] = []
        if not self.fsm.terminal:
            self.handlers[self.phase](self.ctx, obs, out)
            low_level_tick(self.ctx, obs, out)
        self.note_commanded(out)
        self.last_step = StepRecord(self._row(obs, out), self.guidance.take_prediction(), obs)
        return out

    def fail(self, t_s: float, reason: str) -> None:
        """The safety supervisor's entry: an internal error (hold, then land; abort_kind internal_error)."""
        self.handle(ev.InternalError(t_s, reason))

    def note_commanded(self, out: list[ev.Command]) -> None:
        """Remember the modes we asked for (also the safety supervisor's): only those are not a
        takeover (see `watch.py`)."""
        sv = self.supervision
        for c in out:
            if isinstance(c, ev.SetMode):
                sv.commanded_modes.add(self.profile.parse_mode(c.mode))
                sv.in_control = True
            elif isinstance(c, ev.Land):
                sv.commanded_modes.add(FlightMode.LAND)
                sv.in_control = True
            elif isinstance(c, ev.Hold):
                sv.commanded_modes.add(FlightMode.HOLD)
                sv.in_control = True
            elif isinstance(c, ev.Arm):
                sv.in_control = True

    def fire(self, event: ev.Event) -> None:
        """Apply `event` to the FSM (which records the transition) and run the entry actions of a new phase."""
        before = self.fsm.phase
        self.fsm.handle(event)
        if self.fsm.phase is not before:
            self._enter(self.fsm.phase, event)

    def _enter(self, phase: Phase, event: ev.Event) -> None:
        t = event.t_s
        back_to_approach = isinstance(event, ev.FunnelLeft)  # the same leg continues
        if phase in _GROUP_STARTS or (phase is P.APPROACH and not back_to_approach):
            self.supervision.group_start_t = t
        if phase is P.APPROACH and back_to_approach:
            # climbing back from a miss (descend or contact): the camera lost the payload under the body
            # on the way down; it gets the full target_lost_s again to see it from the approach
            self.guidance.legs.lost_since = None
        if phase in _LEG_STARTS and not back_to_approach:
            retry = phase is P.APPROACH and isinstance(event, ev.GraspRetry)
            self.guidance.start_leg(len(self.mission.route.approach_via_m) if retry else 0)  # retry: straight back
        if phase in (P.TRANSIT, P.RETURN) and self.obs is not None:
            self.guidance.yaw_hold = self.obs.yaw_rad
        if phase in _TRAJECTORY_MODE:
            self.mode.zeta = 0
        self.ctx.timers.reset()

    def _update_clearance(self, obs: Observation) -> None:
        """Hull clearance to the mission's ellipses at 10 Hz (the simulator's truth replaces it there)."""
        sv = self.supervision
        if self.mission.obstacles and self.phase is not P.PREFLIGHT and obs.t_s >= sv.clearance_next_t:
            sv.clearance_next_t = obs.t_s + 0.1
            self.stats.min_clearance_m = min(self.stats.min_clearance_m, self.ctx.site.clearance_at(obs.position_m[:2]))

    def landing_allowed(self, obs: Observation) -> bool:
        """No obstacle ellipse under the hull (a vertical landing here touches only the ground)."""
        return self.ctx.site.landing_allowed(obs)

    def _row(self, obs: Observation, out: list[ev.Command]) -> dict[str, Any]:
        zeta = self.mode.zeta
        row = signal_row(obs, out, phase=self.phase.value, zeta=zeta, c_lock=self.perception.c_lock,
                         mass_est_kg=self.stats.payload_mass_kg, mpc_row=self.guidance.mpc_row,
                         force_cmd=self.mode.force_cmd, nominal_force_n=self.mission.grasp.nominal_force_n,
                         detection_m=self.last_detection_m)
        if zeta:
            self.guidance.forget_mpc_row()
        return row
