"""The descend handler (paper Fig. 3, Remark 2): from the funnel top down to contact.

  trajectory mode (zeta = 0)  the approach's MPC inside the funnel, descent speed capped; pushed more
                              than `_LEAVE_RADIUS_M` from the payload: back to the approach.
  the hover                   once the membrane is `grasp.engage_height_m` above the payload top and
                              inside the funnel radius: hover on the GCS's low level, first at the look
                              point for a fresh camera fix (`look_hover.py`), then over the payload,
                              taring the load cell; centred (or after `_CENTRE_WAIT_S`): zeta = 1.
  force mode (zeta = 1)       the force controller descends at its approach speed until contact; a
                              membrane well below the payload top (a miss) or a stalled descent (the
                              hull on the payload's edge) climbs back to the approach.
`tick_descend(ctx, obs, out)` takes a `GraspContext`, as every grasp handler.
"""

from __future__ import annotations

import math

from aerocommon.types import Vec3
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.capacity import note_empty_hover
from gcs.planner.context import GraspContext
from gcs.planner.estimate_filter import xy_low_passed
from gcs.planner.observation import GRIPPER_OPEN, Observation
from gcs.planner.phase_state import DescentState, GraspAttempt, LookPoint
from gcs.planner.phases.flight import tick_approach
from gcs.planner.phases.force_mode import contact_stats, force_step
from gcs.planner.phases.look_hover import look_point, looked, saw_payload
from gcs.planner.sway import SWAY_SIGMAS, HoverHold, hover_hold, slewed

__all__ = ["descent_stalled", "tick_descend"]

_LEAVE_RADIUS_M = 1.0  # descend -> approach when pushed this far (xy) from the payload
# The engage window (issue 27): the final descent starts once the body has dwelt `_ENGAGE_DWELL_S` this
# close (xy) to the hold point, slow; in gusts the window widens from `_CENTRED_M` after `_CENTRE_WAIT_S`
# to `_WINDOW_MAX_M` over as long again, never beyond (4.4 cm off, the membrane met a 6 cm payload's edge: a 62 N spike);
# `_ENGAGE_GIVE_UP_S` in the hover without such a dwell ends the attempt with the numbers (before the
# contact phase's time-out, which would say less).
_CENTRED_M = 0.02
_CENTRE_WAIT_S = 10.0
_WINDOW_MAX_M = 0.03
_ENGAGE_DWELL_S = 0.2
_ENGAGE_SPEED_M_S = 0.08
_ENGAGE_GIVE_UP_S = 60.0
_LULL_WAIT_S = 20.0  # beside an obstacle: the longest wait for the sway to fit the margin (issue 27)
_ARRIVED_M = 0.05  # the hover's error counts as sway once the vehicle came this close to the hold point
# membrane this far below the expected contact height (the payload top) on the low-passed estimate
# without a contact force: it missed the payload. >= 3 sigma of the estimate's altitude error (PX4
# EKF2 RTK/vision: 2 cm noise (+) 3 cm bias -> 3 x 3.6 cm); a 1-2 cm margin misreads the bias as a miss
_MISS_MARGIN_M = 0.12
# force mode's approach: under 3 cm of descent in 1.5 s (0.1 m/s asked) and no contact force = the hull
# rests on the payload's edge (`px4` seed 6: 8 s stuck, then it slipped off and hit at 0.57 m/s, 32 N)
_DESCENT_STALL_S = 1.5
_STALL_DZ_M = 0.03


def tick_descend(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    target, _ = ctx.guidance.target(ctx.perception)
    if ctx.descent.look_fix is not None:  # the look's fix: later ones, taken on the way over, are cut by the image edge
        target = ctx.descent.look_fix
    top = ctx.mission.payload.position_m[2]
    ctx.controllers.estimate_lp.update(obs)
    if ctx.mode.zeta == 0 and not _trajectory_mode(ctx, obs, out, target, top):
        return
    _force_mode(ctx, obs, out, top)


def _trajectory_mode(ctx: GraspContext, obs: Observation, out: list[ev.Command], target: Vec3, top: float) -> bool:
    """zeta = 0: the MPC down the funnel, then the hover. Returns whether force mode starts this tick."""
    m, lc = ctx.mission, ctx.controllers.load_cell
    d_xy = math.dist(obs.position_m[:2], target[:2])
    if d_xy > _LEAVE_RADIUS_M:
        # the next descent hovers again: a fresh tare and a fresh look (a tare that finished out
        # here would otherwise let it go down on the old fix; seen in 1.5 m/s gusts)
        ctx.descent.leave()
        lc.request()
        ctx.fire(ev.FunnelLeft(obs.t_s))
        tick_approach(ctx, obs, out)
        return False
    gap = ctx.site.membrane_gap(obs, top)
    soft = obs.gripper_state == GRIPPER_OPEN  # a retry waits for the membrane to fluidize again
    in_hover = ctx.descent.hover_t_s is not None
    funnel_radius = ctx.guidance.mpc.config.grasp.funnel_radius_m
    if not (in_hover or (gap < m.grasp.engage_height_m and d_xy < funnel_radius and soft)):
        tick_approach(ctx, obs, out)
        if out and isinstance(out[-1], ev.VelocitySetpoint):  # cap the descent speed
            v = out[-1].velocity_m_s
            cap = 0.3 if gap > 0.3 else 0.15
            out[-1] = ev.VelocitySetpoint((v[0], v[1], max(v[2], -cap)), out[-1].yaw_rate_rad_s)
        return False
    if (not lc.done or in_hover) and not _hover(ctx, obs, out, target, top):
        return False
    _engage(ctx, obs, target)
    return True


def _hover(ctx: GraspContext, obs: Observation, out: list[ev.Command], target: Vec3, top: float) -> bool:
    """Hover on the GCS's own low level (SMC hold + xy cascade, learning the wind): first behind the
    payload for a fresh camera fix, then over it; TARE and learn the free-air baseline. Returns whether
    the hover is over (centred, tared) and the final descent may start."""
    m, d, c, g = ctx.mission, ctx.descent, ctx.controllers, ctx.guidance
    lc, lp, fc, ll = c.load_cell, c.estimate_lp, c.fc, c.low_level
    if d.hover_t_s is None:
        d.hover_t_s = obs.t_s
        lc.start(obs.t_s)
        look = look_point(m.camera, ctx.site.clearance_at, target, obs.yaw_rad)
        if look is not None:
            x, y, g.yaw_hold = look
            d.look, d.look_fix = LookPoint(x, y), None
    if d.look is not None and looked(d, obs, lp, g.yaw_hold, ctx.perception.tracker.last_accept_t_s):
        if not saw_payload(d, ctx.perception.tracker.last_accept_t_s):
            # a camera that has seen it sees nothing where the payload should be: it moved
            # (tipped and rolled, pushed); never grasp the floor on the old fix
            ctx.fire(ev.TargetLost(obs.t_s, "payload not seen from the look point before the final descent "
                                            "(moved or gone)", AbortKind.PAYLOAD_ABSENT))
            return False
        d.look, d.look_fix = None, target
        d.hover_t_s = obs.t_s  # the centring wait starts now
        d.sway.reset()  # moving over the payload: the look hover's sway was about another point
        d.sway_on, d.hold_xy = False, None
    hh = hover_hold((target[0], target[1]), ctx.site.clearance_at, d.sway.rms(obs.t_s)) if d.look is None else None
    if hh is not None:  # over the payload: the hold point moves off it slowly, as far as the margin asks
        d.hold_xy = slewed(d.hold_xy, hh.xy, obs.t_s - d.hold_t_s if d.hold_t_s is not None else 0.0)
    hold_xy = d.hold_xy if hh is not None and d.hold_xy is not None else (
        (d.look.x_m, d.look.y_m) if d.look is not None else (target[0], target[1]))
    d.hold_t_s = obs.t_s
    ll.hold_xy = hold_xy
    _measure_sway(d, obs.t_s, (lp.position_m[0] - hold_xy[0], lp.position_m[1] - hold_xy[1]))
    step = lc.update(obs.t_s, obs.force_n if c.take_force_sample(obs) else None)
    if step.send_tare:
        out.append(ev.GripperTare())
    z_hover = top + m.vehicle.gripper_offset_m + m.grasp.engage_height_m - 0.02
    hold = fc.hold(obs.t_s, z_hover, lp.z_m, lp.vz_m_s)
    out.append(sp := ll.force_setpoint(xy_low_passed(obs, lp), fc, hold.thrust_n, g.yaw_hold))
    note_empty_hover(c, ctx.stats, sp.thrust_normalized, lp.vz_m_s, obs.t_s)  # the empty hover point (issue 25)
    if hh is None or not _lull(ctx, obs, hh):
        return False
    if not (step.done and _dwelt(ctx, obs, hh, math.dist(lp.position_m[:2], hold_xy), math.hypot(*lp.velocity_xy_m_s))):
        return False
    d.hover_t_s = None
    d.engage_xy = hold_xy
    return True


def engage_window_m(hover_s: float) -> float:
    """The xy window the final descent may start in, `hover_s` into the hover over the payload."""
    widen = min(max((hover_s - _CENTRE_WAIT_S) / _CENTRE_WAIT_S, 0.0), 1.0)
    return _CENTRED_M + widen * (_WINDOW_MAX_M - _CENTRED_M)


def _dwelt(ctx: GraspContext, obs: Observation, hh: HoverHold, error_m: float, speed_m_s: float) -> bool:
    """Inside the engage window, slow, for `_ENGAGE_DWELL_S`; gives up after `_ENGAGE_GIVE_UP_S`."""
    d = ctx.descent
    hover_s = obs.t_s - d.hover_t_s if d.hover_t_s is not None else 0.0
    window = engage_window_m(hover_s)
    if error_m < window and speed_m_s < _ENGAGE_SPEED_M_S:
        d.inside_since_t_s = d.inside_since_t_s if d.inside_since_t_s is not None else obs.t_s
    else:
        d.inside_since_t_s = None
    if hover_s > _ENGAGE_GIVE_UP_S:
        rms = d.sway.rms(obs.t_s)
        sway = f"; the measured sway is {rms * 100:.1f} cm RMS" if rms is not None else ""
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.TIMEOUT, (
            f"hover over the payload: never {window * 100:.0f} cm from it, slow, for {_ENGAGE_DWELL_S:g} s "
            f"in {_ENGAGE_GIVE_UP_S:g} s{sway}")))
        return False
    return d.inside_since_t_s is not None and obs.t_s - d.inside_since_t_s >= _ENGAGE_DWELL_S


def _measure_sway(d: DescentState, t_s: float, error_xy_m: tuple[float, float]) -> None:
    """The hold error is sway once the vehicle has arrived at the hold point (not the move to it)."""
    d.sway_on = d.sway_on or math.hypot(*error_xy_m) < _ARRIVED_M
    if d.sway_on:
        d.sway.add(t_s, error_xy_m)


def _lull(ctx: GraspContext, obs: Observation, hh: HoverHold) -> bool:
    """Over the payload: may the final descent start with the sway margin kept? Waits up to
    `_LULL_WAIT_S` for one; then refuses the payload (`payload_unreachable`, with the numbers)."""
    d = ctx.descent
    if hh.descent_ok:
        d.short_since_t_s = None
        return True
    if d.short_since_t_s is None:
        d.short_since_t_s = obs.t_s
    elif obs.t_s - d.short_since_t_s > _LULL_WAIT_S:
        rms = hh.need_m / SWAY_SIGMAS
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.PAYLOAD_UNREACHABLE, (
            f"hover over the payload: the hull has {hh.clearance_m:.2f} m of clearance to the nearest obstacle "
            f"there, but the measured sway ({rms * 100:.1f} cm RMS over {d.sway.window_s:g} s) asks for "
            f"{SWAY_SIGMAS:g} x that = {hh.need_m:.2f} m; no lull in {_LULL_WAIT_S:g} s, so the vehicle cannot "
            "descend onto it without touching")))
    return False


def _engage(ctx: GraspContext, obs: Observation, target: Vec3) -> None:
    """zeta = 1 where the camera saw the payload: the force controller takes over the descent."""
    fc, lc = ctx.controllers.fc, ctx.controllers.load_cell
    ctx.mode.zeta = 1
    ctx.grasp.descent_ref = None
    ctx.guidance.yaw_hold = obs.yaw_rad
    ctx.descent.estimate_at_contact_m = target
    fc.reset(obs.t_s)
    fc.contact.threshold_n = lc.threshold_n
    # contact where the camera saw the payload, or where the hover held off it, away from an obstacle
    xy, ctx.descent.engage_xy = ctx.descent.engage_xy or (target[0], target[1]), None
    ctx.controllers.low_level.hold_xy = xy


def _force_mode(ctx: GraspContext, obs: Observation, out: list[ev.Command], top: float) -> None:
    """zeta = 1 until contact; a miss or a stall climbs back to the approach (and re-tares)."""
    c, grasp = ctx.controllers, ctx.grasp
    lp = c.estimate_lp
    lp_gap = lp.position_m[2] - ctx.mission.vehicle.gripper_offset_m - top
    missed = lp_gap < -_MISS_MARGIN_M  # no contact force well below where contact was due: beside it
    if c.fc.contact.contact_t_s is None and (missed or descent_stalled(grasp, obs.t_s, lp.z_m)):
        # the membrane is beside the payload, not on it, or the hull rests on its edge (no force, no
        # descent): climb back and approach again (re-tare)
        grasp.descent_ref = None
        c.load_cell.request()
        ctx.descent.look_fix = None
        ctx.fire(ev.FunnelLeft(obs.t_s))
        tick_approach(ctx, obs, out)
        return
    cmd = force_step(ctx, obs, out)
    contact_stats(ctx, obs, settle=False)
    if cmd.contact:
        grasp.z_contact_m = obs.position_m[2]
        ctx.stats.contact_speed_m_s = abs(obs.velocity_m_s[2])
        ctx.fire(ev.ContactDetected(obs.t_s, obs.force_n, abs(obs.velocity_m_s[2])))


def descent_stalled(grasp: GraspAttempt, t_s: float, z_m: float) -> bool:
    """Force mode's approach to contact (0.1 m/s down) made under `_STALL_DZ_M` of progress in
    `_DESCENT_STALL_S` without a contact force: something other than the membrane carries the vehicle."""
    ref = grasp.descent_ref
    if ref is None or z_m < ref[1] - _STALL_DZ_M or not math.isfinite(ref[1]):
        grasp.descent_ref = (t_s, z_m)
        return False
    return t_s - ref[0] >= _DESCENT_STALL_S
