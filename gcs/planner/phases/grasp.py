"""Phase handlers of the grasp: descend, contact, close, lift (and weigh), release (paper Fig. 3).

  descend   the approach's MPC inside the funnel, descent speed capped; once the membrane is
            `grasp.engage_height_m` above the payload top and inside the funnel radius: zeta = 1,
            the force controller descends at its approach speed until contact (Remark 2).
  contact   force tracking (41) + SMC (40) until steady state -> CLOSE.   close: until CLOSED (jammed).
  lift      zeta = 0, climb `lift_height_m`, hover and weigh (load cell): held -> transit with the mass
            as feed-forward; not held -> reopen and retry, then abort.
  release   OPEN over the drop-off, hold until the payload is let go.
Each handler is `tick_<phase>(runner, obs, out)`, as in `flight_phases.py`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from gcs.force import ForceCommand, ForceController, GraspVerdict, PayloadWeigher
from gcs.planner import events as ev
from gcs.planner.estimate_filter import xy_low_passed
from gcs.planner.fsm import Phase
from gcs.planner.guidance import hold_velocity
from gcs.planner.observation import GRIPPER_CLOSED, GRIPPER_OPEN, Observation
from gcs.planner.phase_state import GraspAttempt
from gcs.planner.phases.flight import tick_approach
from gcs.planner.phases.look_hover import look_point, looked, saw_payload

if TYPE_CHECKING:
    from gcs.planner.runner import MissionRunner

__all__ = ["low_level_tick", "progress_note", "tick_close", "tick_contact", "tick_descend",
           "tick_lift", "tick_release"]

_G0 = 9.80665
_LEAVE_RADIUS_M = 1.0  # descend -> approach when pushed this far (xy) from the payload
_CENTRED_M = 0.02  # final descent starts with the body this close (xy) to the camera's payload estimate
_CENTRE_WAIT_S = 10.0  # ... or after this long in the hover (gusts), whichever first
# membrane this far below the expected contact height (the payload top) on the low-passed estimate
# without a contact force: it missed the payload. >= 3 sigma of the estimate's altitude error (PX4
# EKF2 RTK/vision: 2 cm noise (+) 3 cm bias -> 3 x 3.6 cm); a 1-2 cm margin misreads the bias as a miss
_MISS_MARGIN_M = 0.12
_STALL_S = 3.0  # lift: climbing at under a quarter of the commanded speed this long = cannot lift
# contact: the load cell back under the contact threshold this long = the membrane is not on the payload
# (slid off its edge, or the hull sits on it: `px4` seed 6 pressed on nothing for the 30 s timeout)
_CONTACT_LOST_S = 2.0
# force mode's approach: under 3 cm of descent in 1.5 s (0.1 m/s asked) and no contact force = the hull
# rests on the payload's edge (`px4` seed 6: 8 s stuck, then it slipped off and hit at 0.57 m/s, 32 N)
_DESCENT_STALL_S = 1.5
_STALL_DZ_M = 0.03


def tick_descend(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    target, _ = r.guidance.target(r.perception)
    if r.look_fix is not None:  # the look's fix: later ones, taken on the way over, are cut by the image edge
        target = r.look_fix
    top = r.m.payload.position_m[2]
    d_xy = math.dist(obs.position_m[:2], target[:2])
    lp = r.estimate_lp
    lp.update(obs)
    if r.zeta == 0:
        if d_xy > _LEAVE_RADIUS_M:
            r.hover_t_s, r.look, r.look_fix = None, None, None
            # the next descent hovers again: a fresh tare and a fresh look (a tare that finished out
            # here would otherwise let it go down on the old fix; seen in 1.5 m/s gusts)
            r.load_cell.request()
            r.fire(ev.FunnelLeft(obs.t_s))
            tick_approach(r, obs, out)
            return
        gap = r.membrane_gap(obs, top)
        soft = obs.gripper_state == GRIPPER_OPEN  # a retry waits for the membrane to fluidize again
        in_hover = r.hover_t_s is not None
        if in_hover or (gap < r.m.grasp.engage_height_m and d_xy < r.mpc.config.grasp.funnel_radius_m and soft):
            lc = r.load_cell
            if not lc.done or in_hover:
                # hover on the GCS's own low level (SMC hold + xy cascade, learning the wind): first
                # behind the payload for a fresh camera fix, then over it; TARE and learn the free-air
                # baseline; descend once centred
                if r.hover_t_s is None:
                    r.hover_t_s = obs.t_s
                    lc.start(obs.t_s)
                    look = look_point(r, target, obs.yaw_rad)
                    if look is not None:
                        x, y, r.guidance.yaw_hold = look
                        r.look, r.look_fix = [x, y, math.nan], None
                if r.look is not None and looked(r, obs):
                    if not saw_payload(r):
                        # a camera that has seen it sees nothing where the payload should be: it moved
                        # (tipped and rolled, pushed); never grasp the floor on the old fix
                        r.fire(ev.TargetLost(obs.t_s, "payload not seen from the look point before the "
                                                       "final descent (moved or gone)"))
                        return
                    r.look, r.look_fix = None, target
                    r.hover_t_s = obs.t_s  # the centring wait starts now
                r.low_level.hold_xy = (target[0], target[1]) if r.look is None else (r.look[0], r.look[1])
                step = lc.update(obs.t_s, obs.force_n if r.take_force_sample(obs) else None)
                if step.send_tare:
                    out.append(ev.GripperTare())
                z_hover = top + r.m.vehicle.gripper_offset_m + r.m.grasp.engage_height_m - 0.02
                hold = r.fc.hold(obs.t_s, z_hover, lp.z_m, lp.vz_m_s)
                out.append(r.low_level.force_setpoint(xy_low_passed(obs, lp), r.fc, hold.thrust_n, r.guidance.yaw_hold))
                centred = (math.dist(lp.position_m[:2], target[:2]) < _CENTRED_M
                           and math.hypot(*lp.velocity_xy_m_s) < 0.05)
                if r.look is not None or not (step.done and (centred or obs.t_s - r.hover_t_s > _CENTRE_WAIT_S)):
                    return
                r.hover_t_s = None
            r.zeta = 1
            r.grasp.descent_ref = None
            r.guidance.yaw_hold = obs.yaw_rad
            r.estimate_at_contact_m = target
            r.fc.reset(obs.t_s)
            r.fc.contact.threshold_n = lc.threshold_n
            r.low_level.hold_xy = (target[0], target[1])  # contact where the camera saw the payload
        else:
            tick_approach(r, obs, out)
            if out and isinstance(out[-1], ev.VelocitySetpoint):  # cap the descent speed
                v = out[-1].velocity_m_s
                cap = 0.3 if gap > 0.3 else 0.15
                out[-1] = ev.VelocitySetpoint((v[0], v[1], max(v[2], -cap)), out[-1].yaw_rate_rad_s)
            return
    lp_gap = lp.position_m[2] - r.m.vehicle.gripper_offset_m - top
    missed = lp_gap < -_MISS_MARGIN_M  # no contact force well below where contact was due: beside it
    if r.fc.contact.contact_t_s is None and (missed or _descent_stalled(r.grasp, obs.t_s, lp.z_m)):
        # the membrane is beside the payload, not on it, or the hull rests on its edge (no force, no
        # descent): climb back and approach again (re-tare)
        r.grasp.descent_ref = None
        r.load_cell.request()
        r.look_fix = None
        r.fire(ev.FunnelLeft(obs.t_s))
        tick_approach(r, obs, out)
        return
    cmd = _force_step(r, obs, out)
    _contact_stats(r, obs, settle=False)
    if cmd.contact:
        r.grasp.z_contact_m = obs.position_m[2]
        r.stats.contact_speed_m_s = abs(obs.velocity_m_s[2])
        r.fire(ev.ContactDetected(obs.t_s, obs.force_n, abs(obs.velocity_m_s[2])))


def _descent_stalled(grasp: GraspAttempt, t_s: float, z_m: float) -> bool:
    """Force mode's approach to contact (0.1 m/s down) made under `_STALL_DZ_M` of progress in
    `_DESCENT_STALL_S` without a contact force: something other than the membrane carries the vehicle."""
    ref = grasp.descent_ref
    if ref is None or z_m < ref[1] - _STALL_DZ_M or not math.isfinite(ref[1]):
        grasp.descent_ref = (t_s, z_m)
        return False
    return t_s - ref[0] >= _DESCENT_STALL_S


def _force_step(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> ForceCommand:
    """One force-mode tick (zeta = 1): the controller's thrust (on the tared reading), the xy hold's tilt."""
    new = r.take_force_sample(obs)
    lp = r.estimate_lp
    lp.update(obs)
    f: float | None = None
    if new and math.isfinite(obs.force_n):  # (NaN goes to the controller: its own FAULT path)
        use, fault = r.load_cell.check(obs.force_n)
        f = r.load_cell.corrected(obs.force_n) if use else None
        if fault is not None:
            f = math.nan  # the controller holds its altitude (FAULT) for this tick
            # the GCS works, its sensor does not: the grasp cannot be force-controlled (DESIGN.md's kinds)
            r.fire(ev.LimitExceeded(obs.t_s, "grasp_failed", f"phase {r.phase.value}: load cell implausible: "
                                    f"{fault} (sensor fault; no force control without it)"))
        new = use or fault is not None
    elif new:
        f = obs.force_n
    cmd = r.fc.step(obs.t_s, f, lp.z_m, lp.vz_m_s,
                    beta=obs.beta if math.isfinite(obs.beta) else None,
                    gripper_state=obs.gripper_state if obs.gripper_state >= 0 else None,
                    f_m_t_s=obs.force_t_s if new else None)
    r.force_cmd = cmd
    out.append(r.low_level.force_setpoint(xy_low_passed(obs, lp), r.fc, cmd.thrust_n, r.guidance.yaw_hold))
    return cmd


def _contact_stats(r: MissionRunner, obs: Observation, settle: bool = True) -> None:
    f = r.load_cell.corrected(obs.force_n)
    if not math.isfinite(f) or r.load_cell.implausible(obs.force_n) is not None:  # not a contact force
        return
    peak = r.stats.contact_force_peak_n
    r.stats.contact_force_peak_n = f if peak is None else max(peak, f)
    if not settle:
        return
    nominal = r.m.grasp.nominal_force_n
    if not r.grasp.settled and abs(f - nominal) < 0.1 * nominal:
        r.grasp.settled = True
    if r.grasp.settled:
        r.stats.contact_forces_n.append(f)


def tick_contact(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    cmd = _force_step(r, obs, out)
    if r.phase is not Phase.CONTACT:  # _force_step aborted (load-cell fault): one event per tick
        return
    _contact_stats(r, obs)
    if cmd.fault is not None:
        r.fire(ev.LimitExceeded(obs.t_s, "internal_error", f"phase contact: {cmd.fault}"))
    elif cmd.close_gripper:
        out.append(ev.GripperClose())
        r.fire(ev.ForceSteady(obs.t_s, obs.force_n))
    elif _contact_lost(r.fc, r.grasp, obs.t_s):
        r.load_cell.request()  # climb back, re-tare, a fresh camera fix and another descent
        r.look_fix, r.grasp.unloaded_since = None, None
        r.fire(ev.FunnelLeft(obs.t_s))


def _contact_lost(fc: ForceController, grasp: GraspAttempt, t_s: float) -> bool:
    """The filtered load cell has stayed under the contact threshold for `_CONTACT_LOST_S`."""
    f = fc.filter.value_n
    if f is None or f > fc.contact.threshold_n:
        grasp.unloaded_since = None
        return False
    if grasp.unloaded_since is None:
        grasp.unloaded_since = t_s
    return t_s - grasp.unloaded_since >= _CONTACT_LOST_S


def tick_close(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    cmd = _force_step(r, obs, out)
    if r.phase is not Phase.CLOSE:  # _force_step aborted (load-cell fault)
        return
    _contact_stats(r, obs)
    if cmd.closed or obs.gripper_state == GRIPPER_CLOSED:
        r.fire(ev.Jammed(obs.t_s, obs.beta))
        if math.isnan(r.grasp.z_contact_m):
            r.grasp.z_contact_m = obs.position_m[2]


def tick_lift(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    g = r.m.grasp
    lift = r.lift
    xy = obs.position_m[:2] if lift.hover_since is None else lift.hold_xy
    z_goal = r.grasp.z_contact_m + g.lift_height_m
    if lift.hover_since is None:
        lift.hold_xy = (obs.position_m[0], obs.position_m[1])
        if obs.position_m[2] < z_goal - 0.05:
            out.append(ev.VelocitySetpoint((0.0, 0.0, g.lift_speed_m_s), 0.0))
            _watch_climb(r, obs, g.lift_speed_m_s)
            return
        lift.hover_since = obs.t_s
        lift.weigher = PayloadWeigher(r.force_cfg.grasp_min_weight_n, r.force_cfg.weigh_time_s)
        lift.weigher.start(obs.t_s)
    out.append(hold_velocity(obs, (xy[0], xy[1]), z_goal))
    if lift.weigher is None:
        msg = f"mission {r.m.name!r}: weighing without a weigher"
        raise RuntimeError(msg)
    if r.take_force_sample(obs):
        res = lift.weigher.update(obs.force_t_s, r.load_cell.corrected(obs.force_n))
    else:
        res = lift.weigher.result
    if res.verdict is GraspVerdict.HELD:
        too_heavy = _capacity_problem(r, res.payload_mass_kg)
        if too_heavy is not None:
            r.stats.payload_mass_kg = res.payload_mass_kg
            r.fire(ev.LimitExceeded(obs.t_s, "payload_too_heavy", too_heavy))
            return
        r.stats.grasped = True
        r.stats.payload_mass_kg = res.payload_mass_kg
        r.fc.mass.set_payload(res.payload_mass_kg)
        r.fire(ev.GraspConfirmed(obs.t_s, res.payload_mass_kg))
    elif res.verdict is GraspVerdict.NOT_HELD:
        mass = max(-res.mean_force_n / _G0, 0.0) if math.isfinite(res.mean_force_n) else 0.0
        pull = r.low_level.lift_peak_pull_n
        if pull > 2.0 * r.force_cfg.grasp_min_weight_n:  # it hung on the membrane, then slipped out
            forces = r.stats.contact_forces_n
            f_act = sum(forces) / len(forces) if forces else g.nominal_force_n
            hold_n = r.m.control.hold_per_activation * f_act
            out.append(ev.GripperOpen())
            r.fire(ev.LimitExceeded(obs.t_s, "payload_too_heavy",
                                    f"phase lift: the payload pulled {pull:.2f} N ({pull / _G0:.3f} kg with the "
                                    f"climb's acceleration) and slipped out; expected holding force {hold_n:.1f} N "
                                    f"(activation {f_act:.2f} N x {r.m.control.hold_per_activation:g})"))
            return
        out.append(ev.GripperOpen())
        if r.attempt < g.max_attempts:
            r.attempt += 1
            r.grasp = GraspAttempt()
            r.load_cell.request()
            r.fire(ev.GraspRetry(obs.t_s, mass, r.attempt))
        else:
            r.fire(ev.GraspFailed(obs.t_s, mass, r.attempt))


def tick_release(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    d = r.m.dropoff
    rel = r.release
    if rel.opened_t is None:
        rel.opened_t = obs.t_s
        rel.z_m = obs.position_m[2]
        out.append(ev.GripperOpen())
    out.append(hold_velocity(obs, d.center_m, rel.z_m, vmax=0.2))
    since = obs.t_s - rel.opened_t
    # the payload stands on the ground: leave once it is let go and the membrane is soft again. Decided
    # from measurements only (the gripper's state, the load cell), never the simulator's attachment flag
    weight_n = (r.stats.payload_mass_kg or r.m.payload.mass_kg) * 9.80665
    hanging = math.isfinite(obs.force_n) and obs.force_n < -0.5 * weight_n  # the load cell still carries it
    if not hanging and since >= 1.0 and (obs.gripper_state == GRIPPER_OPEN or since >= 3.0):
        r.stats.released_xy_m = (obs.position_m[0], obs.position_m[1])
        if r.force is not None:
            r.force.mass.clear()
        r.load_cell.request()  # the next grasp tares again in hover (the old zero held a payload)
        r.fire(ev.Released(obs.t_s))



# ------------------------------------------------------------------------- capacity and authority
def _capacity_problem(r: MissionRunner, payload_kg: float) -> str | None:
    """After the weigh step: can the airframe carry `payload_kg`? None if yes, else the numbers."""
    c = r.m.control
    forces = r.stats.contact_forces_n
    f_act = sum(forces) / len(forces) if forces else r.m.grasp.nominal_force_n
    hold_n = c.hold_per_activation * f_act
    weight_n = payload_kg * _G0
    t_max = r.fc.mapping.thrust_max_n
    total_n = (r.m.vehicle.mass_kg + payload_kg) * _G0
    problems = []
    if weight_n * c.holding_margin > hold_n:
        problems.append(f"holding force {hold_n:.1f} N (activation {f_act:.2f} N x {c.hold_per_activation:g}) "
                        f"/ margin {c.holding_margin:g} carries at most {hold_n / c.holding_margin / _G0:.3f} kg")
    if total_n * c.thrust_margin > t_max:
        most = t_max / c.thrust_margin / _G0 - r.m.vehicle.mass_kg
        problems.append(f"thrust {t_max:.1f} N (from the hover thrust) / margin {c.thrust_margin:g} carries at most "
                        f"{max(most, 0.0):.3f} kg of payload")
    if not problems:
        return None
    return f"phase lift: weighed {payload_kg:.3f} kg ({weight_n:.2f} N); " + "; ".join(problems)


def _watch_climb(r: MissionRunner, obs: Observation, v_cmd: float) -> None:
    """Lift: a climb that does not happen (px4_velocity: the thrust is the autopilot's) is too heavy."""
    ll = r.low_level
    if obs.velocity_m_s[2] >= 0.25 * v_cmd:
        ll.climb_stall_since = None
        return
    if ll.climb_stall_since is None:
        ll.climb_stall_since = obs.t_s
    elif obs.t_s - ll.climb_stall_since > _STALL_S:
        f = r.load_cell.corrected(obs.force_n)
        carried = f" carrying {max(-f, 0.0) / _G0:.3f} kg (load cell)" if math.isfinite(f) else ""
        r.fire(ev.LimitExceeded(obs.t_s, "payload_too_heavy",
                                f"phase lift: climbing at {obs.velocity_m_s[2]:.2f} m/s for {_STALL_S:.1f} s, "
                                f"below a quarter of the commanded {v_cmd:.2f} m/s{carried}"))


def low_level_tick(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    """After the phase handler: fly trajectory mode as attitude + thrust (`paper`), watch saturation."""
    if r.force is None or r.fsm.terminal:
        return
    ll = r.low_level
    if r.phase is Phase.LIFT and math.isfinite(obs.force_n):
        ll.lift_peak_pull_n = max(ll.lift_peak_pull_n, -r.load_cell.corrected(obs.force_n))
    elif r.phase is not Phase.LIFT:
        ll.lift_peak_pull_n = 0.0
    if r.zeta == 0:
        ll.hold_xy = None  # the next force mode holds where it starts
        if r.phase is Phase.LIFT and not r.stats.grasped and math.isfinite(obs.force_n):
            f_ff = r.load_cell.corrected(obs.force_n)  # (40)'s f_m: the hanging payload before it is weighed
        elif r.phase is Phase.RELEASE and math.isfinite(obs.force_n):
            f_ff = r.load_cell.corrected(obs.force_n) + r.fc.mass.payload_mass_kg * _G0  # ground takes the load
        else:
            f_ff = 0.0
        if r.phase not in (Phase.LAND, Phase.ABORT_LAND, Phase.TAKEOFF):  # the autopilot's land detector decides
            ll.fly(obs, r.fc, out, f_ff, always=r.phase is Phase.LIFT)
        if not any(isinstance(c, ev.AttitudeThrustSetpoint) for c in out):
            ll.saturated_for_s = 0.0
    limit = r.m.control.saturation_time_s
    if ll.saturated_for_s > limit and r.phase is not Phase.ABORT_LAND:
        kind = "payload_too_heavy" if r.phase in (Phase.CLOSE, Phase.LIFT, Phase.TRANSIT, Phase.RELEASE) \
            else "internal_error"
        t_max = r.fc.mapping.thrust_max_n
        r.fire(ev.LimitExceeded(obs.t_s, kind, f"phase {r.phase.value}: thrust {ll.last_thrust_n:.1f} N asked, "
                                f"limit {t_max:.1f} N, saturated for {ll.saturated_for_s:.1f} s "
                                f"(limit {limit:.1f} s)"))


def progress_note(r: MissionRunner, obs: Observation) -> str:
    """What a phase had reached when it timed out (for aborted_reason): the measured values."""
    top = r.m.payload.position_m[2]
    if r.phase in (Phase.DESCEND, Phase.APPROACH):
        target, _ = r.guidance.target(r.perception)
        return (f" (membrane {r.membrane_gap(obs, top):.2f} m above the payload top, "
                f"{math.dist(obs.position_m[:2], target[:2]):.2f} m from it in xy; engage below "
                f"{r.m.grasp.engage_height_m:.2f} m within {r.mpc.config.grasp.funnel_radius_m:.2f} m)")
    if r.phase in (Phase.CONTACT, Phase.CLOSE):
        f = r.load_cell.corrected(obs.force_n)
        return f" (force {f:.2f} N of {r.m.grasp.nominal_force_n:.2f} N, gripper state {obs.gripper_state})"
    if r.phase is Phase.LIFT:
        z_goal = r.grasp.z_contact_m + r.m.grasp.lift_height_m
        return f" (altitude {obs.position_m[2]:.2f} m of {z_goal:.2f} m)"
    return ""
