"""The dry run's phase handlers (`aerograsp run --no-grasp`, issue 22 item 5): the route, nothing touched.

A dry run flies a mission with no gripper (a stock PX4, or a gripper not yet trusted) so that the operator
can check frames, obstacles and failsafes before the first grasp: preflight -> takeoff -> approach ->
transit -> return -> land -> done (`fsm.py`, Rule 2). These two handlers replace the approach's and the
transit's (`runner.DRY_RUN_HANDLERS`); the others are the normal ones. Nothing here emits a gripper
command, and no detection (or its absence) aborts.

  approach  the via points at cruise altitude, then above the look point (`look_hover.look_point`: the
            camera `LOOK_BACK_M` from the payload estimate, facing it, with `LOOK_CLEAR_M` of hull
            clearance; the wet run's look hover) and straight down to `DRY_LOOK_GAP_M` of membrane above
            the payload top, where the camera still sees it; when no heading clears, above the estimate
            at cruise altitude. The estimate is the camera's once confirmed (the look point moves once
            to it if the camera confirms before the vehicle arrived), else the mission's prior. The hover
            ends as the wet one does: detections kept coming for `LOOK_S` after arriving, else
            `LOOK_WAIT_S` after arriving (no payload: the dry run goes on), else `2 x LOOK_WAIT_S` after
            starting down when it never settles (gusts); then DryRunLooked -> transit.
  transit   straight up to cruise altitude (as the lift climbs), the via points, then over the drop-off
            centre at cruise altitude (no descent); hover
            `DRY_DROPOFF_HOVER_S` there once within `flight.arrive_radius_m` and still; then
            DryRunOverDropoff -> return.
Far from the look point and the drop-off the MPC flies (funnel off); the last `_NEAR_M` are the P-law
(`guidance.hold_velocity`) with a yaw-rate term, as near the ground elsewhere.
"""

from __future__ import annotations

import logging
import math

from aerocommon.types import Vec3
from gcs.mpc import FUNNEL_OFF_Z_SAFE_M
from gcs.planner import events as ev
from gcs.planner.context import GraspContext
from gcs.planner.guidance import hold_velocity
from gcs.planner.observation import Observation
from gcs.planner.phase_state import DryLook, DryRunState
from gcs.planner.phases.look_hover import LOOK_S, LOOK_WAIT_S, look_point

__all__ = ["DRY_DROPOFF_HOVER_S", "DRY_LOOK_GAP_M", "tick_approach", "tick_transit"]

log = logging.getLogger(__name__)

DRY_LOOK_GAP_M = 0.30  # membrane above the payload top at the look hover: clear of it, the payload in view
DRY_DROPOFF_HOVER_S = 3.0  # hover over the drop-off centre this long (where the release would be)
_NEAR_M = 0.30  # within this xy distance of the look point / drop-off: the P-law, straight down to the look
_AT_M = 0.10  # the look point reached: this close in xy and in z ...
_STILL_M_S = 0.15  # ... slower than this ...
_TURNED_RAD = 0.15  # ... and the heading this close to the look heading


def _state(ctx: GraspContext) -> DryRunState:
    if ctx.dry_run is None:
        msg = f"mission {ctx.mission.name!r}: a dry-run handler without a dry run"
        raise RuntimeError(msg)
    return ctx.dry_run


def _hold(obs: Observation, xy: tuple[float, float], z: float, yaw: float | None) -> ev.VelocitySetpoint:
    """The P-law to a point (descending at most 0.3 m/s), turning to `yaw` at up to 0.5 rad/s."""
    cmd = hold_velocity(obs, xy, z, vmax=0.3)
    vx, vy, vz = cmd.velocity_m_s
    rate = 0.0 if yaw is None else max(-0.5, min(0.5, math.remainder(yaw - obs.yaw_rad, 2.0 * math.pi)))
    return ev.VelocitySetpoint((vx, vy, max(vz, -0.3)), rate)


def _look(ctx: GraspContext, dry: DryRunState, target: Vec3, confirmed: bool, yaw: float) -> DryLook:
    """The look hover (computed once, and again once when the camera confirms before arrival)."""
    look = dry.look
    if look is not None and (look.confirmed or not confirmed or dry.arrived_t_s is not None):
        return look
    m = ctx.mission
    point = look_point(m.camera, ctx.site.clearance_at, target, yaw)
    if point is None:  # a tight space: no heading clears; hover above the estimate at cruise altitude
        look = DryLook(target[0], target[1], ctx.guidance.cruise_z_m, yaw, confirmed)
    else:
        z = m.payload.position_m[2] + m.vehicle.gripper_offset_m + DRY_LOOK_GAP_M
        look = DryLook(point[0], point[1], z, point[2], confirmed)
    log.info("dry run: look hover at (%.2f, %.2f, %.2f) m, heading %.2f rad, on the %s", look.x_m, look.y_m,
             look.z_m, look.yaw_rad, "camera's estimate" if confirmed else "mission's prior")
    dry.look = look
    return look


def tick_approach(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    """The via points, then the look hover beside the payload estimate; DryRunLooked once it is over."""
    g, dry = ctx.guidance, _state(ctx)
    target, confirmed = g.target(ctx.perception)
    yaw_ref = g.camera_yaw(obs, target)
    goal, final = g.leg_goal(obs, ctx.mission.route.approach_via_m, (target[0], target[1], g.cruise_z_m))
    if not final:
        out.append(g.velocity(obs, goal, target, float(ctx.perception.c_lock), FUNNEL_OFF_Z_SAFE_M, yaw_ref, ctx.stats))
        return
    look = _look(ctx, dry, target, confirmed, yaw_ref)
    t, d_xy = obs.t_s, math.dist(obs.position_m[:2], (look.x_m, look.y_m))
    if dry.near_t_s is None and d_xy < _NEAR_M:
        dry.near_t_s = t
    if dry.near_t_s is None:  # on the way, at cruise altitude (or the look's, when higher)
        high = (look.x_m, look.y_m, max(g.cruise_z_m, look.z_m))
        out.append(g.velocity(obs, high, target, float(ctx.perception.c_lock), FUNNEL_OFF_Z_SAFE_M, look.yaw_rad,
                              ctx.stats))
        return
    out.append(_hold(obs, (look.x_m, look.y_m), look.z_m, look.yaw_rad))
    if dry.arrived_t_s is None and d_xy < _AT_M and abs(obs.position_m[2] - look.z_m) < _AT_M \
            and math.hypot(*obs.velocity_m_s) < _STILL_M_S \
            and abs(math.remainder(obs.yaw_rad - look.yaw_rad, 2.0 * math.pi)) < _TURNED_RAD:
        dry.arrived_t_s = t
    seen_t = ctx.perception.tracker.last_accept_t_s
    arrived = dry.arrived_t_s
    if arrived is not None:
        seen = seen_t is not None and seen_t - arrived >= LOOK_S
        if seen or t - arrived > LOOK_WAIT_S:
            _looked(ctx, t, seen, target, confirmed)
    elif t - dry.near_t_s > 2.0 * LOOK_WAIT_S:  # never settled there: the look is over anyway
        _looked(ctx, t, seen_t is not None and seen_t >= dry.near_t_s, target, confirmed)


def _looked(ctx: GraspContext, t_s: float, seen: bool, target: Vec3, confirmed: bool) -> None:
    if confirmed:  # the summary's payload_estimate_error_m: the camera's estimate the look ended on
        ctx.descent.estimate_at_contact_m = target
    if seen:
        log.info("dry run: the camera fixed the payload at (%.2f, %.2f, %.2f) m from the look point", *target)
    else:
        log.info("dry run: no camera fix of the payload from the look point (none there, or not seen); going on")
    ctx.fire(ev.DryRunLooked(t_s, seen))


def tick_transit(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    """The via points, then over the drop-off centre at cruise altitude; DryRunOverDropoff after the hover."""
    g, m, dry = ctx.guidance, ctx.mission, _state(ctx)
    d = m.dropoff
    if not dry.climbed:  # first straight up from the look hover, clear of what stands beside the payload
        dry.climb_xy = dry.climb_xy or (obs.position_m[0], obs.position_m[1])
        if obs.position_m[2] < g.cruise_z_m - 0.1:
            out.append(_hold(obs, dry.climb_xy, g.cruise_z_m, None))
            return
        dry.climbed = True
    goal, final = g.leg_goal(obs, m.route.transit_via_m, (*d.center_m, g.cruise_z_m))
    dist = math.dist(obs.position_m[:2], d.center_m)
    if final and (dist < _NEAR_M or dry.over_dropoff_t_s is not None):
        out.append(_hold(obs, d.center_m, g.cruise_z_m, None))
    else:
        p_vis = (d.center_m[0], d.center_m[1], d.ground_z_m)
        out.append(g.velocity(obs, goal, p_vis, 0.0, FUNNEL_OFF_Z_SAFE_M, g.yaw_hold, ctx.stats))
    if final and dry.over_dropoff_t_s is None and dist < m.flight.arrive_radius_m \
            and math.hypot(*obs.velocity_m_s[:2]) < 0.2:
        dry.over_dropoff_t_s = obs.t_s
    if dry.over_dropoff_t_s is not None and obs.t_s - dry.over_dropoff_t_s >= DRY_DROPOFF_HOVER_S:
        ctx.fire(ev.DryRunOverDropoff(obs.t_s))
