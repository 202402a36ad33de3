"""The sans-IO mission core: observations in, setpoints and commands out, on vehicle time.

Theory of operation
-------------------
The IO layer calls, in this order:
  `preflight(report, t_s)` once (link, COM_OF_LOSS_T, MPC_THR_HOVER, gripper, camera), then per tick
  `on_frame(frame)` for every camera frame that arrived, `step(obs)` with the newest telemetry, and
  `handle(event)` for what only the IO layer can see (LinkLost, CommandRejected, OperatorAbort).
`step` returns the commands of that tick: one setpoint (velocity in trajectory mode zeta = 0, level
attitude + thrust in force mode zeta = 1) plus any discrete commands (arm, mode, gripper, land).
Every phase decision goes through the FSM (`fsm.py`); this module only computes *when* events happen.

Per phase (paper Fig. 1 / Fig. 3):
  takeoff   stream zero velocity, OFFBOARD, arm, climb to the take-off altitude.
  approach  MPC (8) towards the via points, then the payload: p_vis = camera estimate once confirmed
            (else the mission's prior), c_lock from the tracker, the funnel (24)-(27) on the last leg.
  descend   same MPC, inside 0.5 m of the confirmed payload, descent speed capped; once the membrane is
            `grasp.engage_height_m` above the payload top and inside the funnel radius: zeta = 1, the
            force controller descends at its approach speed until contact (Remark 2).
  contact   force tracking (41) + SMC (40) until steady state -> CLOSE.   close: until CLOSED (jammed).
  lift      zeta = 0, climb `lift_height_m`, hover and weigh (load cell): held -> transit with the mass
            as feed-forward; not held -> reopen and retry once, then abort.
  transit   MPC to the drop-off (c_lock = 0), down to the release height.   release: OPEN, wait.
  return    MPC back to home at cruise altitude.   land: slow vertical descent, disarm.
  abort_land  LAND mode until disarmed.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gcs.flightlog.summary import RunStats
from gcs.force import ForceCommand, ForceController, GraspVerdict, PayloadWeigher, ThrustMapConfig
from gcs.mission import events as ev
from gcs.mission.build import force_config, mpc_config, mpc_obstacles, perception_config
from gcs.mission.fsm import MissionFsm, Phase
from gcs.mission.geometry import ClearanceMeter
from gcs.mission.observation import GRIPPER_CLOSED, GRIPPER_OPEN, Observation, PreflightReport
from gcs.mission.schema import Mission
from gcs.mpc import FUNNEL_OFF_Z_SAFE_M, TrajectoryMpc
from gcs.perception import PerceptionPipeline

__all__ = ["MissionRunner"]

log = logging.getLogger(__name__)
P = Phase
_G0 = 9.80665
_OFFBOARD_PHASES = {P.APPROACH, P.DESCEND, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RELEASE, P.RETURN, P.LAND}
_DESCEND_RADIUS_M, _LEAVE_RADIUS_M = 0.5, 1.0


def _clip(v: float, lim: float) -> float:
    return max(-lim, min(lim, v))


class MissionRunner:
    """Flies one mission. Sans-IO: no sockets, no clocks; time comes with the observations.

    Args:
        mission: the validated mission.
        mpc: a ready TrajectoryMpc (compiling takes seconds; tests share one), or None to build it.
        on_row: called with each tick's signal-table row (see gcs.flightlog.signals.COLUMNS).
    """

    def __init__(self, mission: Mission, *, mpc: TrajectoryMpc | None = None,
                 on_row: Callable[[dict[str, Any]], None] | None = None) -> None:
        self.m = m = mission
        self.fsm = MissionFsm(m.name)
        self.mpc = mpc if mpc is not None else TrajectoryMpc(mpc_config(m))
        self.obstacles = mpc_obstacles(m)
        self._clearance = ClearanceMeter(m.ellipses())
        self._t_clearance_next = -math.inf
        self.force_cfg = force_config(m)
        self.force: ForceController | None = None  # built in preflight (needs MPC_THR_HOVER)
        px, py, pz = m.payload.position_m
        self.prior_centre_m = (px, py, pz - 0.5 * m.payload.size_m[1])
        self.perception = PerceptionPipeline(perception_config(m), prior_enu_m=self.prior_centre_m)
        self.stats = RunStats(dropoff_xy_m=m.dropoff.center_m, dropoff_radius_m=m.dropoff.radius_m,
                              nominal_force_n=m.grasp.nominal_force_n)
        self.on_row = on_row
        self.attempt = 1
        self.zeta = 0
        self.obs: Observation | None = None
        self._leg = 0
        self._t_mode_req = self._t_arm_req = self._t_land_req = self._t_disarm_req = -math.inf
        self._t_phase_group = 0.0
        self._t_mpc_next = -math.inf
        self._u = np.zeros(4)
        self._mpc_row: dict[str, Any] = {}
        self._force_cmd: ForceCommand | None = None
        self._last_force_t = -math.inf
        self._offboard_seen = False
        self._t_not_offboard: float | None = None
        self._lost_since: float | None = None
        self._near_since: float | None = None
        self._standoff: tuple[float, float] | None = None
        self._yaw_ref: float | None = None
        self._z_contact = math.nan
        self._hover_since: float | None = None
        self._weigher: PayloadWeigher | None = None
        self._t_release_cmd: float | None = None
        self._still_since: float | None = None
        self._yaw_hold = m.home.yaw_rad
        self._settled = False
        self._det: tuple[float, float, float] | None = None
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
        self._fire(event)

    def preflight(self, report: PreflightReport, t_s: float) -> None:
        """Apply the preflight rules; moves to takeoff or ends the mission with the reason."""
        problems = []
        if not report.link_ok:
            problems.append("no heartbeat from the autopilot")
        loss_t = report.params.get("COM_OF_LOSS_T")
        if loss_t is None:
            problems.append("cannot read COM_OF_LOSS_T")
        elif not 0.0 < loss_t <= self.m.vehicle.offboard_loss_timeout_s:
            problems.append(f"COM_OF_LOSS_T = {loss_t:g} s, must be in (0, {self.m.vehicle.offboard_loss_timeout_s:g}] s "
                            "so the vehicle fails safe soon after the GCS stops")
        hover = report.params.get("MPC_THR_HOVER")
        if hover is None or not 0.05 < hover < 0.95:
            problems.append(f"MPC_THR_HOVER must be readable and in (0.05, 0.95) (got {hover})")
        if report.gripper_state != GRIPPER_OPEN:
            problems.append(f"gripper must report OPEN before take-off (state {report.gripper_state})")
        if report.camera_ok is False:
            problems.append("camera stream delivered no frame")
        if problems:
            self._fire(ev.PreflightFailed(t_s, "; ".join(problems)))
            return
        self.force = ForceController(self.force_cfg, ThrustMapConfig(empty_mass_kg=self.m.vehicle.mass_kg,
                                                                     hover_thrust=float(hover)))
        self._fire(ev.PreflightPassed(t_s))

    def on_frame(self, frame: Any) -> list[Any]:
        """Feed one camera frame (vehicle-time stamped); returns the detection records for the log."""
        records = self.perception.process(frame)
        for r in records:
            if r.accepted:
                self._det = (r.x_m, r.y_m, r.z_m)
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
            handler = getattr(self, f"_tick_{self.phase.value}", None)
            if handler is not None:
                handler(obs, out)
        self._row(obs, out)
        return out

    def _fire(self, event: ev.Event) -> None:
        before = self.fsm.phase
        self.events.append(event)
        self.fsm.handle(event)
        if self.fsm.phase is not before:
            self._enter(self.fsm.phase, event)

    def _enter(self, phase: Phase, event: ev.Event) -> None:
        t = event.t_s
        group_start = {P.TAKEOFF, P.CONTACT, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND}
        if phase in group_start or (phase is P.APPROACH and not isinstance(event, ev.FunnelLeft)):
            self._t_phase_group = t
        if phase in (P.APPROACH, P.TRANSIT, P.RETURN) and not isinstance(event, ev.FunnelLeft):
            self._leg = 0
            self._near_since = None
            self._lost_since = None
            self._standoff = None
        if phase in (P.TRANSIT, P.RETURN) and self.obs is not None:
            self._yaw_hold = self.obs.yaw_rad
        if phase is P.APPROACH and isinstance(event, ev.GraspRetry):
            self._leg = len(self.m.route.approach_via_m)  # straight back to the payload
        if phase in (P.APPROACH, P.LIFT, P.TRANSIT, P.RETURN, P.LAND, P.ABORT_LAND):
            self.zeta = 0
        self._hover_since = None
        self._still_since = None

    # ------------------------------------------------------------------------------ supervision
    def _watch(self, obs: Observation) -> None:
        """Failsafe and timeouts: the autopilot left OFFBOARD, or a phase group took too long."""
        if self._offboard_seen and not obs.armed and self.phase in _OFFBOARD_PHASES - {P.LAND}:
            self._fire(ev.FailsafeEngaged(obs.t_s, "DISARMED"))  # disarmed in the air: crash or kill switch
            return
        if obs.mode == "OFFBOARD":
            self._offboard_seen = True
            self._t_not_offboard = None
        elif self.phase in _OFFBOARD_PHASES and self._offboard_seen and not (
                self.phase is P.LAND and obs.mode == "LAND" and self._t_land_req > -math.inf):
            if self._t_not_offboard is None:
                self._t_not_offboard = obs.t_s
            elif obs.t_s - self._t_not_offboard > 0.5:
                self._fire(ev.FailsafeEngaged(obs.t_s, obs.mode or "unknown"))
                return
        to = self.m.timeouts
        limits = {P.PREFLIGHT: to.preflight_s, P.TAKEOFF: to.takeoff_s, P.APPROACH: to.approach_s,
                  P.DESCEND: to.approach_s, P.CONTACT: to.contact_s, P.CLOSE: to.contact_s, P.LIFT: to.contact_s,
                  P.TRANSIT: to.transit_s, P.RELEASE: to.transit_s, P.RETURN: to.transit_s, P.LAND: to.land_s,
                  P.ABORT_LAND: to.land_s}
        limit = limits.get(self.phase)
        if limit is not None and obs.t_s - self._t_phase_group > limit:
            self._fire(ev.PhaseTimeout(obs.t_s, self.phase.value, limit))

    def _update_clearance(self, obs: Observation) -> None:
        """Hull clearance to the mission's ellipses at 10 Hz (the simulator's truth replaces it there)."""
        if self.obstacles and self.phase is not P.PREFLIGHT and obs.t_s >= self._t_clearance_next:
            self._t_clearance_next = obs.t_s + 0.1
            d = self._clearance.distance(obs.position_m[:2])
            self.stats.min_clearance_m = min(self.stats.min_clearance_m, d - self.m.vehicle.body_radius_m)

    # ---------------------------------------------------------------------------------- helpers
    @property
    def _fc(self) -> ForceController:
        if self.force is None:
            msg = f"mission {self.m.name!r}: force mode in phase {self.phase.value} before a passed preflight"
            raise RuntimeError(msg)
        return self.force

    def _membrane_gap(self, obs: Observation, top_z: float) -> float:
        return obs.position_m[2] - self.m.vehicle.gripper_offset_m - top_z

    def _target(self) -> tuple[tuple[float, float, float], bool]:
        """Payload centre (camera estimate once confirmed, else the prior) and whether confirmed."""
        est = self.perception.estimate_enu_m
        if self.perception.confirmed and est is not None:
            return (float(est[0]), float(est[1]), float(est[2])), True
        return self.prior_centre_m, False

    def _hold_velocity(self, obs: Observation, xy: tuple[float, float], z: float, vmax: float = 0.5,
                       vz: float | None = None) -> ev.VelocitySetpoint:
        vx = _clip(0.8 * (xy[0] - obs.position_m[0]), vmax)
        vy = _clip(0.8 * (xy[1] - obs.position_m[1]), vmax)
        vz_cmd = _clip(1.0 * (z - obs.position_m[2]), 0.5) if vz is None else vz
        return ev.VelocitySetpoint((vx, vy, vz_cmd), 0.0)

    def _mpc(self, obs: Observation, goal: tuple[float, float, float], p_vis: tuple[float, float, float],
             c_lock: float, z_safe: float, yaw_ref: float) -> ev.VelocitySetpoint:
        """Re-solve (8) at the MPC rate; hold u in between. u is in the yaw frame -> world ENU."""
        c, s = math.cos(obs.yaw_rad), math.sin(obs.yaw_rad)
        vx, vy, vz = obs.velocity_m_s
        if obs.t_s >= self._t_mpc_next:
            self._t_mpc_next = obs.t_s + 1.0 / self.m.vehicle.mpc_rate_hz - 1e-9
            x0 = [*obs.position_m, obs.yaw_rad, c * vx + s * vy, -s * vx + c * vy, vz, obs.yaw_rate_rad_s]
            params = self.mpc.params_for_goal(x0, goal, yaw_ref, p_vis, c_lock, z_safe, self.obstacles)
            res = self.mpc.solve(x0, params, obs.t_s)
            self._u = np.asarray(res.u, dtype=float) if res.ok else np.zeros(4)
            self.stats.mpc_solve_s.append(res.solve_time_s)
            self._mpc_row = {"mpc_cost": res.cost, "mpc_solve_ms": res.solve_time_s * 1e3,
                             "mpc_iterations": res.iterations, "mpc_status": str(res.status.value
                             if hasattr(res.status, "value") else res.status),
                             "ref_x_m": params.p_ref_m[0], "ref_y_m": params.p_ref_m[1], "ref_z_m": params.p_ref_m[2],
                             "ref_yaw_rad": yaw_ref, "vis_x_m": p_vis[0], "vis_y_m": p_vis[1], "vis_z_m": p_vis[2],
                             "c_lock": c_lock}
        u = self._u
        return ev.VelocitySetpoint((c * u[0] - s * u[1], s * u[0] + c * u[1], float(u[2])), float(u[3]))

    # ----------------------------------------------------------------------------------- phases
    def _tick_takeoff(self, obs: Observation, out: list[ev.Command]) -> None:
        home = self.m.home.position_m
        z_goal = home[2] + self.m.flight.takeoff_altitude_m
        t_in = obs.t_s - self.fsm.t_phase_s
        if obs.mode != "OFFBOARD" or not obs.armed:
            out.append(ev.VelocitySetpoint((0.0, 0.0, 0.0), 0.0))
            if obs.mode != "OFFBOARD" and t_in >= 0.5 and obs.t_s - self._t_mode_req >= 1.0:
                self._t_mode_req = obs.t_s
                out.append(ev.SetMode("OFFBOARD"))
            elif obs.mode == "OFFBOARD" and not obs.armed and obs.t_s - self._t_arm_req >= 1.0:
                self._t_arm_req = obs.t_s
                out.append(ev.Arm())
            return
        out.append(self._hold_velocity(obs, home[:2], z_goal, vmax=0.3))
        if obs.position_m[2] >= z_goal - 0.1:
            self._fire(ev.TakeoffReached(obs.t_s, obs.position_m[2]))

    def _approach_goal(self, obs: Observation) -> tuple[tuple[float, float, float], bool]:
        """(MPC goal, on the final leg)."""
        via = self.m.route.approach_via_m
        alt = self.m.home.position_m[2] + self.m.flight.cruise_altitude_m
        while self._leg < len(via) and math.dist(obs.position_m[:2], via[self._leg]) < self.m.route.via_radius_m:
            self._leg += 1
        if self._leg < len(via):
            return (via[self._leg][0], via[self._leg][1], alt), False
        (tx, ty, _), confirmed = self._target()
        top = self.m.payload.position_m[2]
        if confirmed:
            self._standoff = None
            return (tx, ty, top + self.m.vehicle.gripper_offset_m + 0.5 * self.m.grasp.engage_height_m), True
        # not seen yet: look from a stand-off point where the camera's optical axis meets the estimate
        # (directly above it the payload is below the field of view)
        if self._standoff is None:
            dx, dy = obs.position_m[0] - tx, obs.position_m[1] - ty
            norm = math.hypot(dx, dy) or 1.0
            pitch = math.radians(max(self.m.camera.mount_pitch_down_deg, 10.0))
            dist = min(max((alt - top) / math.tan(pitch), 1.0), 4.0)
            self._standoff = (tx + dx / norm * dist, ty + dy / norm * dist)
        return (self._standoff[0], self._standoff[1], alt), True

    def _tick_approach(self, obs: Observation, out: list[ev.Command]) -> None:
        goal, final = self._approach_goal(obs)
        target, confirmed = self._target()
        c_lock = float(self.perception.c_lock)
        z_safe = self.m.home.position_m[2] + self.m.flight.safety_altitude_m if final else FUNNEL_OFF_Z_SAFE_M
        if math.dist(obs.position_m[:2], target[:2]) > 1.0 or self._yaw_ref is None:
            # point the camera at the payload; near it the bearing is ill-defined, so keep the last one
            bearing = math.atan2(target[1] - obs.position_m[1], target[0] - obs.position_m[0])
            self._yaw_ref = bearing - math.radians(self.m.camera.mount_yaw_deg)
        yaw_ref = self._yaw_ref
        cmd = self._mpc(obs, goal, target, c_lock, z_safe, yaw_ref)
        t = obs.t_s
        if self.phase is P.APPROACH and final:
            d_xy = math.dist(obs.position_m[:2], target[:2])
            if confirmed:
                self._near_since = None
                self._lost_since = None if c_lock else (self._lost_since if self._lost_since is not None else t)
                if self._lost_since is not None and t - self._lost_since > self.m.timeouts.target_lost_s:
                    self._fire(ev.TargetLost(t, f"no detection for {self.m.timeouts.target_lost_s:g} s"))
                    return
                if d_xy < _DESCEND_RADIUS_M:
                    self._fire(ev.FunnelEntered(t))
            elif self._standoff is not None and math.dist(obs.position_m[:2], self._standoff) < 0.5:
                self._near_since = self._near_since if self._near_since is not None else t
                if t - self._near_since > self.m.timeouts.search_s:
                    self._fire(ev.TargetLost(t, f"payload not seen within {self.m.timeouts.search_s:g} s of "
                                                f"looking at its estimated position"))
                    return
        out.append(cmd)

    def _tick_descend(self, obs: Observation, out: list[ev.Command]) -> None:
        target, _ = self._target()
        top = self.m.payload.position_m[2]
        d_xy = math.dist(obs.position_m[:2], target[:2])
        if self.zeta == 0:
            if d_xy > _LEAVE_RADIUS_M:
                self._fire(ev.FunnelLeft(obs.t_s))
                self._tick_approach(obs, out)
                return
            gap = self._membrane_gap(obs, top)
            soft = obs.gripper_state == GRIPPER_OPEN  # a retry waits for the membrane to fluidize again
            if gap < self.m.grasp.engage_height_m and d_xy < self.mpc.config.grasp.funnel_radius_m and soft:
                self.zeta = 1
                self._yaw_hold = obs.yaw_rad
                self.estimate_at_contact_m = target
                self._fc.reset(obs.t_s)
            else:
                self._tick_approach(obs, out)
                if out and isinstance(out[-1], ev.VelocitySetpoint):  # cap the descent speed
                    v = out[-1].velocity_m_s
                    cap = 0.3 if gap > 0.3 else 0.15
                    out[-1] = ev.VelocitySetpoint((v[0], v[1], max(v[2], -cap)), out[-1].yaw_rate_rad_s)
                return
        cmd = self._force_step(obs, out)
        self._contact_stats(obs, settle=False)
        if cmd.contact:
            self._z_contact = obs.position_m[2]
            self.stats.contact_speed_m_s = abs(obs.velocity_m_s[2])
            self._fire(ev.ContactDetected(obs.t_s, obs.force_n, abs(obs.velocity_m_s[2])))

    def _force_step(self, obs: Observation, out: list[ev.Command]) -> ForceCommand:
        force = self._fc
        new = math.isfinite(obs.force_t_s) and obs.force_t_s > self._last_force_t
        if new:
            self._last_force_t = obs.force_t_s
        cmd = force.step(obs.t_s, obs.force_n if new else None, obs.position_m[2], obs.velocity_m_s[2],
                              beta=obs.beta if math.isfinite(obs.beta) else None,
                              gripper_state=obs.gripper_state if obs.gripper_state >= 0 else None,
                              f_m_t_s=obs.force_t_s if new else None)
        self._force_cmd = cmd
        out.append(ev.AttitudeThrustSetpoint(self._yaw_hold, cmd.thrust_n, cmd.thrust_norm))
        return cmd

    def _contact_stats(self, obs: Observation, settle: bool = True) -> None:
        f = obs.force_n
        if not math.isfinite(f):
            return
        peak = self.stats.contact_force_peak_n
        self.stats.contact_force_peak_n = f if peak is None else max(peak, f)
        if not settle:
            return
        if not self._settled and abs(f - self.m.grasp.nominal_force_n) < 0.1 * self.m.grasp.nominal_force_n:
            self._settled = True
        if self._settled:
            self.stats.contact_forces_n.append(f)

    def _tick_contact(self, obs: Observation, out: list[ev.Command]) -> None:
        cmd = self._force_step(obs, out)
        self._contact_stats(obs)
        if cmd.fault is not None:
            self._fire(ev.PhaseTimeout(obs.t_s, f"contact ({cmd.fault})", 0.0))
        elif cmd.close_gripper:
            out.append(ev.GripperClose())
            self._fire(ev.ForceSteady(obs.t_s, obs.force_n))

    def _tick_close(self, obs: Observation, out: list[ev.Command]) -> None:
        cmd = self._force_step(obs, out)
        self._contact_stats(obs)
        if cmd.closed or obs.gripper_state == GRIPPER_CLOSED:
            self._fire(ev.Jammed(obs.t_s, obs.beta))
            self._z_contact = obs.position_m[2] if math.isnan(self._z_contact) else self._z_contact

    def _tick_lift(self, obs: Observation, out: list[ev.Command]) -> None:
        g = self.m.grasp
        xy = obs.position_m[:2] if self._hover_since is None else self._hold_xy
        z_goal = self._z_contact + g.lift_height_m
        if self._hover_since is None:
            self._hold_xy = (obs.position_m[0], obs.position_m[1])
            if obs.position_m[2] < z_goal - 0.05:
                out.append(ev.VelocitySetpoint((0.0, 0.0, g.lift_speed_m_s), 0.0))
                return
            self._hover_since = obs.t_s
            self._weigher = PayloadWeigher(self.force_cfg.grasp_min_weight_n, self.force_cfg.weigh_time_s)
            self._weigher.start(obs.t_s)
        out.append(self._hold_velocity(obs, xy, z_goal))
        if self._weigher is None:
            msg = f"mission {self.m.name!r}: weighing without a weigher"
            raise RuntimeError(msg)
        new = math.isfinite(obs.force_t_s) and obs.force_t_s > self._last_force_t
        if new:
            self._last_force_t = obs.force_t_s
            res = self._weigher.update(obs.force_t_s, obs.force_n)
        else:
            res = self._weigher.result
        if res.verdict is GraspVerdict.HELD:
            self.stats.grasped = True
            self.stats.payload_mass_kg = res.payload_mass_kg
            self._fc.mass.set_payload(res.payload_mass_kg)
            self._fire(ev.GraspConfirmed(obs.t_s, res.payload_mass_kg))
        elif res.verdict is GraspVerdict.NOT_HELD:
            mass = max(-res.mean_force_n / _G0, 0.0) if math.isfinite(res.mean_force_n) else 0.0
            out.append(ev.GripperOpen())
            if self.attempt < g.max_attempts:
                self.attempt += 1
                self._settled = False
                self._z_contact = math.nan
                self._fire(ev.GraspRetry(obs.t_s, mass, self.attempt))
            else:
                self._fire(ev.GraspFailed(obs.t_s, mass, self.attempt))

    def _leg_goal(self, obs: Observation, via: tuple[tuple[float, float], ...], end: tuple[float, float, float],
                  ) -> tuple[tuple[float, float, float], bool]:
        alt = self.m.home.position_m[2] + self.m.flight.cruise_altitude_m
        while self._leg < len(via) and math.dist(obs.position_m[:2], via[self._leg]) < self.m.route.via_radius_m:
            self._leg += 1
        if self._leg < len(via):
            return (via[self._leg][0], via[self._leg][1], alt), False
        return end, True

    def _tick_transit(self, obs: Observation, out: list[ev.Command]) -> None:
        d = self.m.dropoff
        z_rel = d.ground_z_m + self.m.flight.release_height_m + self.m.payload.size_m[1] + self.m.vehicle.gripper_offset_m
        goal, final = self._leg_goal(obs, self.m.route.transit_via_m, (*d.center_m, z_rel))
        p_vis = (d.center_m[0], d.center_m[1], d.ground_z_m)
        z_safe = d.ground_z_m + self.m.flight.safety_altitude_m if final else FUNNEL_OFF_Z_SAFE_M
        cmd = self._mpc(obs, goal, p_vis, 0.0, z_safe, self._yaw_hold)
        if final:
            near = math.dist(obs.position_m[:2], d.center_m) < 0.5
            if near and obs.position_m[2] < z_rel + 0.4:  # the final metres straight down, gently
                cmd = self._hold_velocity(obs, d.center_m, z_rel, vmax=0.2)
                vz = max(cmd.velocity_m_s[2], -0.2)
                if obs.position_m[2] < z_rel + 0.05:  # set it down: creep until the ground carries it
                    vz = -0.06
                cmd = ev.VelocitySetpoint((cmd.velocity_m_s[0], cmd.velocity_m_s[1], vz), 0.0)
            weight_n = (self.stats.payload_mass_kg or self.m.payload.mass_kg) * _G0
            on_ground = math.isfinite(obs.force_n) and obs.force_n > -0.5 * weight_n
            low = obs.position_m[2] < z_rel - 0.15  # never hunt for the ground below this
            if math.dist(obs.position_m[:2], d.center_m) < self.m.flight.arrive_radius_m \
                    and obs.position_m[2] < z_rel + 0.05 and (on_ground or low):
                self._fire(ev.AtDropoff(obs.t_s))
                cmd = ev.VelocitySetpoint((0.0, 0.0, 0.0), 0.0)
        out.append(cmd)

    def _tick_release(self, obs: Observation, out: list[ev.Command]) -> None:
        d = self.m.dropoff
        z_rel = obs.position_m[2] if self._hover_since is None else self._z_release
        if self._hover_since is None:
            self._hover_since = obs.t_s
            self._z_release = z_rel
            self._t_release_cmd = obs.t_s
            out.append(ev.GripperOpen())
        out.append(self._hold_velocity(obs, d.center_m, z_rel, vmax=0.2))
        since = obs.t_s - (self._t_release_cmd if self._t_release_cmd is not None else obs.t_s)
        # the payload stands on the ground: leave once it is let go and the membrane is soft again
        if not obs.payload_attached and since >= 1.0 and (obs.gripper_state == GRIPPER_OPEN or since >= 3.0):
            self.stats.released_xy_m = (obs.position_m[0], obs.position_m[1])
            if self.force is not None:
                self.force.mass.clear()
            self._fire(ev.Released(obs.t_s))

    def _tick_return(self, obs: Observation, out: list[ev.Command]) -> None:
        home = self.m.home.position_m
        alt = home[2] + self.m.flight.cruise_altitude_m
        goal, final = self._leg_goal(obs, self.m.route.return_via_m, (home[0], home[1], alt))
        out.append(self._mpc(obs, goal, (home[0], home[1], home[2]), 0.0, FUNNEL_OFF_Z_SAFE_M, self._yaw_hold))
        if final and math.dist(obs.position_m[:2], home[:2]) < self.m.flight.arrive_radius_m * 2 \
                and math.hypot(*obs.velocity_m_s[:2]) < 0.2:
            self._fire(ev.AtHome(obs.t_s))

    def _tick_land(self, obs: Observation, out: list[ev.Command]) -> None:
        f = self.m.flight
        home = self.m.home.position_m
        gap = self._membrane_gap(obs, home[2])
        vz = -f.land_descent_m_s if gap > f.land_slow_height_m else -f.touchdown_speed_m_s
        if self.stats.landing_speed_m_s is None and gap < 0.01:
            self.stats.landing_speed_m_s = abs(obs.velocity_m_s[2])
        if not obs.armed:
            self._fire(ev.Landed(obs.t_s, self.stats.landing_speed_m_s or 0.0))
            return
        out.append(self._hold_velocity(obs, home[:2], home[2], vmax=0.2, vz=vz))
        # on the gripper: hand over to AUTO.LAND, whose land detector idles the motors and disarms
        # (COM_DISARM_LAND) much sooner than an OFFBOARD velocity loop pushing into the ground
        if self.stats.landing_speed_m_s is not None and obs.t_s - self._t_land_req > 2.0 and obs.mode != "LAND":
            self._t_land_req = obs.t_s
            out.append(ev.Land())
        self._still_since = (self._still_since if self._still_since is not None else obs.t_s) if obs.landed else None
        if self._still_since is not None and obs.t_s - self._still_since > 3.0 and obs.t_s - self._t_disarm_req > 1.0:
            self._t_disarm_req = obs.t_s
            out.append(ev.Disarm())

    def _tick_abort_land(self, obs: Observation, out: list[ev.Command]) -> None:
        if not obs.armed:
            self._fire(ev.Landed(obs.t_s, abs(obs.velocity_m_s[2])))
            return
        if obs.mode != "LAND" and obs.t_s - self._t_land_req > 2.0:
            self._t_land_req = obs.t_s
            out.append(ev.Land())
        if obs.landed and obs.t_s - self._t_disarm_req > 3.0:
            self._t_disarm_req = obs.t_s
            out.append(ev.Disarm())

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
        for c in out:
            if isinstance(c, ev.VelocitySetpoint):
                row.update(cmd_vx_m_s=c.velocity_m_s[0], cmd_vy_m_s=c.velocity_m_s[1], cmd_vz_m_s=c.velocity_m_s[2],
                           cmd_yaw_rate_rad_s=c.yaw_rate_rad_s)
                if self._mpc_row and self.zeta == 0:
                    row.update(self._mpc_row)
            elif isinstance(c, ev.AttitudeThrustSetpoint):
                row["u_t_n"] = c.thrust_n
                fc = self._force_cmd
                if fc is not None:
                    row.update(e_f_n=fc.e_f_n, f_ref_n=self.m.grasp.nominal_force_n, ref_z_m=fc.z_ref_m)
        row["c_lock"] = row.get("c_lock", self.perception.c_lock)
        if self._det is not None:
            row.update(det_x_m=self._det[0], det_y_m=self._det[1], det_z_m=self._det[2])
        self._mpc_row = {} if self.zeta else self._mpc_row
        self.on_row(row)
