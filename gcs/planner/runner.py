"""The sans-IO mission core: observations in, setpoints and commands out, on vehicle time.

Theory of operation
-------------------
The IO layer calls, in this order:
  `preflight(report, t_s)` once (link, the autopilot's offboard-loss timeout and hover thrust,
  gripper, camera), then per tick `on_frame(frame)` for every camera frame that arrived, `step(obs)`
  with the newest telemetry, and `handle(event)` for what only the IO layer can see (LinkLost,
  CommandRejected, OperatorAbort).
`step` returns the commands of that tick: one setpoint (velocity in trajectory mode zeta = 0, level
attitude + thrust in force mode zeta = 1) plus any discrete commands (arm, mode, gripper, land).
Every phase decision goes through the FSM (`fsm.py`); this module only computes *when* events happen.
Modes and parameters are the autopilot profile's neutral names (`gcs.autopilot`).

Where things are (paper Fig. 1 / Fig. 3):
  this module        inputs, supervision (failsafe, phase-group timeouts), the FSM wiring, the
                     `PHASE_HANDLERS` table (Phase -> handler) and the signal-table row.
  flight_phases.py   takeoff, approach, transit, return, land, abort_land.
  grasp_phases.py    descend, contact, close, lift (weigh), release; with estimate_filter.py (the
                     filtered estimate force mode flies on) and look_hover.py (the fresh camera fix).
  guidance.py        via points, stand-off, funnel top, camera yaw, the MPC (8) and its hold.
  phase_state.py     the per-phase timers and counters, and when each resets.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from gcs.autopilot import PX4, AutopilotProfile, FlightMode, ParamKey
from gcs.flightlog.summary import RunStats
from gcs.force import ForceCommand, ForceController, ThrustMapConfig
from gcs.force.tare import LoadCellTare
from gcs.mission.schema import Mission
from gcs.mpc import TrajectoryMpc
from gcs.perception import PerceptionPipeline
from gcs.planner import events as ev
from gcs.planner.build import force_config, mpc_config, mpc_obstacles, perception_config
from gcs.planner.estimate_filter import EstimateLowPass
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.geometry import ClearanceMeter
from gcs.planner.guidance import Guidance
from gcs.planner.low_level import LowLevel
from gcs.planner.observation import GRIPPER_OPEN, Observation, PreflightReport
from gcs.planner.phase_state import CommandPacing, GraspAttempt, LandTimers, LiftTimers, ReleaseTimers, Supervision
from gcs.planner.phases import flight as fp
from gcs.planner.phases import grasp as gp

__all__ = ["PHASE_HANDLERS", "MissionRunner", "PhaseHandler"]

log = logging.getLogger(__name__)
P = Phase
# phases flown under external control (PX4 OFFBOARD): leaving it there is the autopilot's failsafe
_EXTERNAL_PHASES = {P.APPROACH, P.DESCEND, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RELEASE, P.RETURN, P.LAND}
_LEG_STARTS = (P.APPROACH, P.TRANSIT, P.RETURN)
_GROUP_STARTS = {P.TAKEOFF, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND}
_TRAJECTORY_MODE = (P.APPROACH, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND)  # entry sets zeta = 0

PhaseHandler = Callable[["MissionRunner", Observation, list[ev.Command]], None]
# every non-terminal phase has exactly one handler (tests/test_mission_runner.py checks the table)
PHASE_HANDLERS: dict[Phase, PhaseHandler] = {
    P.PREFLIGHT: fp.tick_preflight, P.TAKEOFF: fp.tick_takeoff, P.APPROACH: fp.tick_approach,
    P.DESCEND: gp.tick_descend, P.CONTACT: gp.tick_contact, P.CLOSE: gp.tick_close, P.LIFT: gp.tick_lift,
    P.TRANSIT: fp.tick_transit, P.RELEASE: gp.tick_release, P.RETURN: fp.tick_return, P.LAND: fp.tick_land,
    P.ABORT_LAND: fp.tick_abort_land,
}


class MissionRunner:
    """Flies one mission. Sans-IO: no sockets, no clocks; time comes with the observations.

    Args:
        mission: the validated mission.
        mpc: a ready TrajectoryMpc (compiling takes seconds; tests share one), or None to build it.
        on_row: called with each tick's signal-table row (see gcs.flightlog.signals.COLUMNS).
        profile: the autopilot family, for the names of the parameters preflight checks (default PX4).
    """

    def __init__(self, mission: Mission, *, mpc: TrajectoryMpc | None = None,
                 on_row: Callable[[dict[str, Any]], None] | None = None,
                 profile: AutopilotProfile = PX4) -> None:
        self.m = m = mission
        self.profile = profile
        self.fsm = MissionFsm(m.name)
        self.mpc = mpc if mpc is not None else TrajectoryMpc(mpc_config(m))
        self.obstacles = mpc_obstacles(m)
        self._clearance = ClearanceMeter(m.ellipses())
        self.force_cfg = force_config(m)
        self.force: ForceController | None = None  # built in preflight (needs the hover thrust)
        self.low_level = LowLevel(m.control)  # xy hold in force mode; `paper`: every phase (issue 11)
        self.hover_t_s: float | None = None  # start of the tare hover before the final descent
        self.look: list[float] | None = None  # [x, y, t arrived]: hover point for a fresh camera fix
        self.look_fix: tuple[float, float, float] | None = None  # the payload as the look saw it
        self.estimate_lp = EstimateLowPass()  # the descent's centred / missed decisions (noisy estimate)
        self.load_cell = LoadCellTare(m.control.tare_hover_s, m.control.max_plausible_force_n,
                                      m.force.contact_threshold_n, m.force.force_filter_tau_s)
        px, py, pz = m.payload.position_m
        self.prior_centre_m = (px, py, pz - 0.5 * m.payload.size_m[1])
        self.perception = PerceptionPipeline(perception_config(m), prior_enu_m=self.prior_centre_m)
        self.guidance = Guidance(m, self.mpc, self.obstacles, self.prior_centre_m)
        self.stats = RunStats(dropoff_xy_m=m.dropoff.center_m, dropoff_radius_m=m.dropoff.radius_m,
                              nominal_force_n=m.grasp.nominal_force_n)
        self.on_row = on_row
        self.attempt = 1
        self.zeta = 0
        self.obs: Observation | None = None
        self.pacing = CommandPacing()
        self.supervision = Supervision()
        self.grasp = GraspAttempt()
        self.lift, self.release, self.landing = LiftTimers(), ReleaseTimers(), LandTimers()
        self.force_cmd: ForceCommand | None = None  # latest force-mode command, for the log
        self.last_force_t = -math.inf  # vehicle time of the last load-cell sample consumed
        self.last_detection_m: tuple[float, float, float] | None = None
        self.estimate_at_contact_m: tuple[float, float, float] | None = None
        self.events: list[ev.Event] = []

    # ------------------------------------------------------------------------------------ inputs
    @property
    def phase(self) -> Phase:
        return self.fsm.phase

    @property
    def done(self) -> bool:
        return self.fsm.terminal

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
        loss_name = self.profile.param_name(ParamKey.OFFBOARD_LOSS_TIMEOUT)
        loss_t = report.params.get(loss_name)
        limit = self.m.vehicle.offboard_loss_timeout_s
        if loss_t is None:
            problems.append(f"cannot read {loss_name}")
        elif not 0.0 < loss_t <= limit:
            problems.append(f"{loss_name} = {loss_t:g} s, must be in (0, {limit:g}] s "
                            "so the vehicle fails safe soon after the GCS stops")
        hover_name = self.profile.param_name(ParamKey.HOVER_THRUST)
        hover = report.params.get(hover_name)
        if hover is None or not 0.05 < hover < 0.95:
            problems.append(f"{hover_name} must be readable and in (0.05, 0.95) (got {hover})")
        if report.gripper_state != GRIPPER_OPEN:
            problems.append(f"gripper must report OPEN before take-off (state {report.gripper_state})")
        if report.camera_ok is False:
            problems.append("camera stream delivered no frame")
        if problems or hover is None:
            self.fire(ev.PreflightFailed(t_s, "; ".join(problems)))
            return
        self.force = ForceController(self.force_cfg, ThrustMapConfig(empty_mass_kg=self.m.vehicle.mass_kg,
                                                                     hover_thrust=float(hover)))
        self.fire(ev.PreflightPassed(t_s))

    def on_frame(self, frame: Any) -> list[Any]:
        """Feed one camera frame (vehicle-time stamped); returns the detection records for the log."""
        records = self.perception.process(frame)
        for r in records:
            if r.accepted:
                self.last_detection_m = (r.x_m, r.y_m, r.z_m)
                if self.stats.first_detection_t_s is None:
                    self.stats.first_detection_t_s = r.t_s
        return records

    # -------------------------------------------------------------------------------------- tick
    def step(self, obs: Observation) -> list[ev.Command]:
        """One planner tick at obs.t_s. Returns the commands to send now (empty once done)."""
        self.obs = obs
        self.stats.mission_time_s = obs.t_s
        if self.fsm.terminal:
            return []
        self.perception.add_pose(obs.t_s, obs.position_m, obs.q_wxyz)
        self.perception.handle_timer(obs.t_s)
        self._update_clearance(obs)
        self._watch(obs)
        out: list[ev.Command] = []
        if not self.fsm.terminal:
            PHASE_HANDLERS[self.phase](self, obs, out)
            gp.low_level_tick(self, obs, out)
        self.note_commanded(out)
        self._row(obs, out)
        return out

    def fail(self, t_s: float, reason: str) -> None:
        """The safety supervisor's entry: an internal error (hold, then land; abort_kind internal_error)."""
        self.handle(ev.InternalError(t_s, reason))

    def note_commanded(self, out: list[ev.Command]) -> None:
        """Remember the modes we asked for (also the safety supervisor's): only those are not a
        takeover (see `_watch`)."""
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
        """Record `event`, apply it to the FSM and run the entry actions of a new phase."""
        before = self.fsm.phase
        self.events.append(event)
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
            self.guidance.start_leg(len(self.m.route.approach_via_m) if retry else 0)  # retry: straight back
        if phase in (P.TRANSIT, P.RETURN) and self.obs is not None:
            self.guidance.yaw_hold = self.obs.yaw_rad
        if phase in _TRAJECTORY_MODE:
            self.zeta = 0
        self.lift, self.release, self.landing = LiftTimers(), ReleaseTimers(), LandTimers()

    # ------------------------------------------------------------------------------ supervision
    def _watch(self, obs: Observation) -> None:
        """Yield to the pilot and the autopilot, then phase-group timeouts.

        A mode change the runner did not command (DESIGN.md "yields to the pilot") ends our control at
        once: a pilot mode is a takeover, anything else the autopilot's failsafe. It counts from the
        first commanded mode or arm on (take-off included); the FSM then ends the mission without a
        command, so nothing re-arms, re-requests a mode or spams LAND.
        """
        sv = self.supervision
        if sv.external_seen and not obs.armed and self.phase in _EXTERNAL_PHASES - {P.LAND}:
            self.fire(ev.FailsafeEngaged(obs.t_s, "DISARMED"))  # disarmed in the air: crash or kill switch
            return
        if obs.mode == FlightMode.EXTERNAL:  # we fly it: from now on any other mode is someone else's
            sv.external_seen = sv.in_control = True
            sv.commanded_modes.add(FlightMode.EXTERNAL)
        if obs.mode not in (FlightMode.UNKNOWN, sv.last_mode):
            previous, sv.last_mode = sv.last_mode, obs.mode
            uncommanded = obs.mode not in sv.commanded_modes and previous is not FlightMode.UNKNOWN
            if uncommanded and sv.in_control and obs.armed:
                event: ev.Event = (ev.PilotTakeover(obs.t_s, str(obs.mode)) if obs.mode.pilot
                                   else ev.FailsafeEngaged(obs.t_s, str(obs.mode)))
                self.fire(event)
                return
        if sv.in_control and not obs.armed and sv.armed_seen and self.phase is P.TAKEOFF:
            self.fire(ev.FailsafeEngaged(obs.t_s, "DISARMED"))  # disarmed during take-off: never re-arm
            return
        sv.armed_seen = sv.armed_seen or obs.armed
        to = self.m.timeouts
        limits = {P.PREFLIGHT: to.preflight_s, P.TAKEOFF: to.takeoff_s, P.APPROACH: to.approach_s,
                  P.DESCEND: to.approach_s, P.CONTACT: to.contact_s, P.CLOSE: to.contact_s, P.LIFT: to.contact_s,
                  P.TRANSIT: to.transit_s, P.RELEASE: to.transit_s, P.RETURN: to.transit_s, P.LAND: to.land_s,
                  P.ABORT_LAND: to.land_s}
        limit = limits.get(self.phase)
        if limit is not None and obs.t_s - sv.group_start_t > limit:
            self.fire(ev.PhaseTimeout(obs.t_s, self.phase.value + gp.progress_note(self, obs), limit))

    def _update_clearance(self, obs: Observation) -> None:
        """Hull clearance to the mission's ellipses at 10 Hz (the simulator's truth replaces it there)."""
        sv = self.supervision
        if self.obstacles and self.phase is not P.PREFLIGHT and obs.t_s >= sv.clearance_next_t:
            sv.clearance_next_t = obs.t_s + 0.1
            d = self._clearance.distance(obs.position_m[:2])
            self.stats.min_clearance_m = min(self.stats.min_clearance_m, d - self.m.vehicle.body_radius_m)

    # ------------------------------------------------------------------- shared by the handlers
    @property
    def fc(self) -> ForceController:
        """The force controller (exists once preflight passed)."""
        if self.force is None:
            msg = f"mission {self.m.name!r}: force mode in phase {self.phase.value} before a passed preflight"
            raise RuntimeError(msg)
        return self.force

    def landing_allowed(self, obs: Observation) -> bool:
        """No obstacle ellipse under the hull (a vertical landing here touches only the ground)."""
        if not self.obstacles:
            return True
        return bool(self._clearance.distance(obs.position_m[:2]) > self.m.vehicle.body_radius_m)

    def clearance_at(self, p_xy: tuple[float, float]) -> float:
        """Hull clearance [m] at p_xy to the mission's obstacle ellipses (inf without any)."""
        return self._clearance.distance(p_xy) - self.m.vehicle.body_radius_m

    def membrane_gap(self, obs: Observation, top_z: float) -> float:
        """Height of the gripper membrane above `top_z` [m]."""
        return obs.position_m[2] - self.m.vehicle.gripper_offset_m - top_z

    def take_force_sample(self, obs: Observation) -> bool:
        """Whether `obs` carries a load-cell sample not consumed yet (and consume it)."""
        new = math.isfinite(obs.force_t_s) and obs.force_t_s > self.last_force_t
        if new:
            self.last_force_t = obs.force_t_s
        return new

    # -------------------------------------------------------------------------------------- log
    def _row(self, obs: Observation, out: list[ev.Command]) -> None:
        if self.on_row is None:
            return
        row: dict[str, Any] = {
            "t_s": obs.t_s, "phase": self.phase.value, "zeta": self.zeta, "c_lock": self.perception.c_lock,
            "x_m": obs.position_m[0], "y_m": obs.position_m[1], "z_m": obs.position_m[2], "yaw_rad": obs.yaw_rad,
            "vx_m_s": obs.velocity_m_s[0], "vy_m_s": obs.velocity_m_s[1], "vz_m_s": obs.velocity_m_s[2],
            "yaw_rate_rad_s": obs.yaw_rate_rad_s, "f_m_n": obs.force_n, "beta": obs.beta,
            "gripper_state": {0: "OPEN", 1: "TRANSITION", 2: "CLOSED"}.get(obs.gripper_state, ""),
            "payload_attached": obs.payload_attached, "mass_est_kg": self.stats.payload_mass_kg,
        }
        g = self.guidance
        for c in out:
            if isinstance(c, ev.VelocitySetpoint):
                row.update(cmd_vx_m_s=c.velocity_m_s[0], cmd_vy_m_s=c.velocity_m_s[1], cmd_vz_m_s=c.velocity_m_s[2],
                           cmd_yaw_rate_rad_s=c.yaw_rate_rad_s)
                if g.mpc_row and self.zeta == 0:
                    row.update(g.mpc_row)
            elif isinstance(c, ev.AttitudeThrustSetpoint):
                row["u_t_n"] = c.thrust_n
                fc = self.force_cmd
                if fc is not None:
                    row.update(e_f_n=fc.e_f_n, f_ref_n=self.m.grasp.nominal_force_n, ref_z_m=fc.z_ref_m)
        row["c_lock"] = row.get("c_lock", self.perception.c_lock)
        if self.last_detection_m is not None:
            det = self.last_detection_m
            row.update(det_x_m=det[0], det_y_m=det[1], det_z_m=det[2])
        g.mpc_row = {} if self.zeta else g.mpc_row
        self.on_row(row)
