"""Phase handlers of free flight: preflight, takeoff, approach, transit, return, land, abort_land.

Each handler is `tick_<phase>(ctx, obs, out)` with a `FlightContext` (`gcs.planner.context`): it
appends this tick's commands to `out` and fires events through `ctx.fire`. Guidance geometry lives
in `guidance.py`, the grasp in `descend.py` and `grasp.py` of this package.
"""

from __future__ import annotations

import logging
import math

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.autopilot import FlightMode
from gcs.mpc import FUNNEL_OFF_Z_SAFE_M
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.context import FlightContext
from gcs.planner.fsm import Phase
from gcs.planner.guidance import hold_velocity
from gcs.planner.observation import Observation
from gcs.planner.phases.look_hover import LOOK_CLEAR_M
from gcs.planner.search import Search, plan_search
from gcs.planner.sway import away_from_obstacles

log = logging.getLogger(__name__)

__all__ = ["tick_abort_land", "tick_approach", "tick_land", "tick_preflight", "tick_return", "tick_takeoff",
           "tick_transit"]

_HOLD_BEFORE_LAND_S = 2.0  # internal error: hover this long in the autopilot's HOLD before landing
_DESCEND_RADIUS_M = 0.5  # approach -> descend inside this xy distance of the confirmed payload
EXTERNAL = FlightMode.EXTERNAL


def tick_preflight(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """Nothing to command: the IO layer's `preflight(report)` moves the mission on (or its timeout ends it)."""


def tick_takeoff(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """Stream zero velocity, request external control, arm, climb to the take-off altitude."""
    home = ctx.mission.home.position_m
    z_goal = home[2] + ctx.mission.flight.takeoff_altitude_m
    t_in = obs.t_s - ctx.fsm.t_phase_s
    pace = ctx.pacing
    if obs.mode != EXTERNAL or not obs.armed:
        out.append(ev.VelocitySetpoint((0.0, 0.0, 0.0), 0.0))
        if obs.mode != EXTERNAL and t_in >= 0.5 and obs.t_s - pace.mode_t >= 1.0:
            pace.mode_t = obs.t_s
            out.append(ev.SetMode(EXTERNAL))
        elif obs.mode == EXTERNAL and not obs.armed and obs.t_s - pace.arm_t >= 1.0:
            pace.arm_t = obs.t_s
            out.append(ev.Arm())
        return
    out.append(hold_velocity(obs, home[:2], z_goal, vmax=0.3))
    if obs.position_m[2] >= z_goal - 0.1:
        ctx.fire(ev.TakeoffReached(obs.t_s, obs.position_m[2]))


def _start_search(ctx: FlightContext, obs: Observation) -> None:
    """The estimate showed nothing: search the disc its uncertainty and the vehicle's own error leave open."""
    g, m = ctx.guidance, ctx.mission
    (cx, cy, _), _ = g.target(ctx.perception)
    sx, sy = g.legs.standoff or (obs.position_m[0], obs.position_m[1])
    offset = (sx - cx, sy - cy)
    # ring spacing: most of the ground band the (pitched) camera's vertical FoV covers from the stand-off
    band = math.hypot(*offset) * math.tan(math.radians(0.5 * m.camera.vfov_deg))
    radius = m.payload.uncertainty_m + 2.0 * g.estimate_accuracy_m
    plan = plan_search((cx, cy), radius, offset, min(max(0.8 * band, 0.3), 0.6), ctx.site.clearance_at, LOOK_CLEAR_M)
    g.search = Search(plan, obs.t_s, m.timeouts.search_budget_s)
    log.info("approach: payload not seen at its estimate; searching %d points over a %.2f m disc (%d skipped)",
             len(plan.aims), radius, plan.skipped)


def _search_aim(ctx: FlightContext, obs: Observation) -> tuple[float, float, float] | None:
    """Advance the search (None: none under way, or confirmed); sets the approach's stand-off to fly to."""
    g = ctx.guidance
    if g.search is None:
        return None
    if ctx.perception.confirmed:
        g.search = None
        return None
    step = g.search.step(obs.t_s, (obs.position_m[0], obs.position_m[1]), math.hypot(*obs.velocity_m_s[:2]))
    if step is None:
        return None
    standoff, aim = step
    g.legs.standoff = standoff
    return aim[0], aim[1], ctx.mission.payload.position_m[2]


def tick_approach(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """MPC towards the via points, then the payload; on the final leg watch for the funnel and the target."""
    g, m = ctx.guidance, ctx.mission
    aim = _search_aim(ctx, obs)  # a search under way: its stand-off is the goal, its aim point the target
    goal, final = g.approach_goal(obs, ctx.perception)
    target, confirmed = g.target(ctx.perception)
    if aim is not None and not confirmed:
        target = aim
    c_lock = float(ctx.perception.c_lock)
    z_safe = m.home.position_m[2] + m.flight.safety_altitude_m if final else FUNNEL_OFF_Z_SAFE_M
    yaw_ref = g.camera_yaw(obs, target)
    cmd = g.velocity(obs, goal, target, c_lock, z_safe, yaw_ref, ctx.stats)
    t = obs.t_s
    legs = g.legs
    if final and confirmed and (blocked := g.descent_blocked(target)) is not None:  # issue 11: say so at once
        ctx.fire(ev.LimitExceeded(t, AbortKind.PAYLOAD_UNREACHABLE, blocked))
        return
    if ctx.fsm.phase is Phase.APPROACH and final:
        d_xy = math.dist(obs.position_m[:2], target[:2])
        if confirmed:
            legs.near_since = None
            legs.lost_since = None if c_lock else (legs.lost_since if legs.lost_since is not None else t)
            if legs.lost_since is not None and t - legs.lost_since > m.timeouts.target_lost_s:
                ctx.fire(ev.TargetLost(t, f"no detection for {m.timeouts.target_lost_s:g} s"))
                return
            if d_xy < _DESCEND_RADIUS_M:
                ctx.fire(ev.FunnelEntered(t))
        elif g.search is not None:
            if g.search.exhausted(t):
                ctx.fire(ev.TargetLost(t, g.search.report(t), AbortKind.PAYLOAD_ABSENT))
                return
        elif legs.standoff is not None and math.dist(obs.position_m[:2], legs.standoff) < 0.5:
            legs.near_since = legs.near_since if legs.near_since is not None else t
            if t - legs.near_since > m.timeouts.search_s:
                if m.timeouts.search_budget_s <= 0.0:
                    ctx.fire(ev.TargetLost(t, f"payload not seen within {m.timeouts.search_s:g} s of "
                                              f"looking at its estimated position", AbortKind.PAYLOAD_ABSENT))
                    return
                _start_search(ctx, obs)
    out.append(cmd)


def tick_transit(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """MPC to the drop-off (c_lock = 0), then straight down until the ground carries the payload."""
    m = ctx.mission
    d = m.dropoff
    z_rel = d.ground_z_m + m.flight.release_height_m + m.payload.size_m[1] + m.vehicle.gripper_offset_m
    goal, final = ctx.guidance.leg_goal(obs, m.route.transit_via_m, (*d.center_m, z_rel))
    if (away := _exit_point(ctx, obs)) is not None:
        out.append(hold_velocity(obs, away, obs.position_m[2], vmax=0.2))
        return
    p_vis = (d.center_m[0], d.center_m[1], d.ground_z_m)
    z_safe = d.ground_z_m + m.flight.safety_altitude_m if final else FUNNEL_OFF_Z_SAFE_M
    cmd = ctx.guidance.velocity(obs, goal, p_vis, 0.0, z_safe, ctx.guidance.yaw_hold, ctx.stats)
    if final:
        near = math.dist(obs.position_m[:2], d.center_m) < 0.5
        if near and obs.position_m[2] < z_rel + 0.4:  # the final metres straight down, gently
            cmd = hold_velocity(obs, d.center_m, z_rel, vmax=0.2)
            vz = max(cmd.velocity_m_s[2], -0.2)
            if obs.position_m[2] < z_rel + 0.05:  # set it down: creep until the ground carries it
                vz = -0.06
            cmd = ev.VelocitySetpoint((cmd.velocity_m_s[0], cmd.velocity_m_s[1], vz), 0.0)
        weight_n = (ctx.stats.payload_mass_kg or m.payload.mass_kg) * STANDARD_GRAVITY_M_S2
        on_ground = math.isfinite(obs.force_n) and obs.force_n > -0.5 * weight_n
        low = obs.position_m[2] < z_rel - 0.15  # never hunt for the ground below this
        if math.dist(obs.position_m[:2], d.center_m) < m.flight.arrive_radius_m \
                and obs.position_m[2] < z_rel + 0.05 and (on_ground or low):
            ctx.fire(ev.AtDropoff(obs.t_s))
            cmd = ev.VelocitySetpoint((0.0, 0.0, 0.0), 0.0)
    out.append(cmd)


_EXIT_MAX_M = 0.3  # the transit's back-off: at most this far ...
_EXIT_S = 5.0  # ... and this long


def _exit_point(ctx: FlightContext, obs: Observation) -> tuple[float, float] | None:
    """Leaving a payload that stood beside an obstacle: where to back off to, slowly, before the MPC flies
    the leg (None: clear enough, done, or no way out). The MPC's obstacles are soft penalties reaching
    `margin_m` beyond the hull; started inside that reach, it traded the penalty for progress and grazed
    `pillar_se` (campaign seed 1012). Chosen once, at most 0.3 m away and 5 s long; skipped in a corridor,
    where backing off one side brings the other closer."""
    legs, site = ctx.guidance.legs, ctx.site
    if legs.exit_done:
        return None
    xy = (obs.position_m[0], obs.position_m[1])
    if legs.exit_xy is None:
        have, want = site.clearance_at(xy), ctx.guidance.mpc.config.repulsion.margin_m
        away = (away_from_obstacles(xy, site.clearance_at, min(want - have + 0.05, _EXIT_MAX_M))
                if math.isfinite(have) and have < want else None)
        if away is None or site.clearance_at(away) < have + 0.5 * (want - have):
            legs.exit_done = True
            return None
        legs.exit_xy, legs.exit_t_s = away, obs.t_s
    if math.dist(xy, legs.exit_xy) < 0.03 or obs.t_s - legs.exit_t_s > _EXIT_S:
        legs.exit_done = True
        return None
    return legs.exit_xy


def tick_return(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """MPC back to home at cruise altitude."""
    g, m = ctx.guidance, ctx.mission
    home = m.home.position_m
    goal, final = g.leg_goal(obs, m.route.return_via_m, (home[0], home[1], g.cruise_z_m))
    out.append(g.velocity(obs, goal, (home[0], home[1], home[2]), 0.0, FUNNEL_OFF_Z_SAFE_M, g.yaw_hold, ctx.stats))
    if final and math.dist(obs.position_m[:2], home[:2]) < m.flight.arrive_radius_m * 2 \
            and math.hypot(*obs.velocity_m_s[:2]) < 0.2:
        ctx.fire(ev.AtHome(obs.t_s))


def tick_land(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """Slow vertical descent on the gripper, then the autopilot's LAND and a disarm once still."""
    f = ctx.mission.flight
    home = ctx.mission.home.position_m
    pace, stats = ctx.pacing, ctx.stats
    gap = ctx.site.membrane_gap(obs, home[2])
    vz = -f.land_descent_m_s if gap > f.land_slow_height_m else -f.touchdown_speed_m_s
    if stats.landing_speed_m_s is None and gap < 0.01:
        stats.landing_speed_m_s = abs(obs.velocity_m_s[2])
    if not obs.armed:
        ctx.fire(ev.Landed(obs.t_s, stats.landing_speed_m_s or 0.0))
        return
    out.append(hold_velocity(obs, home[:2], home[2], vmax=0.2, vz=vz))
    # on the gripper: hand over to the autopilot's LAND, whose land detector idles the motors and disarms
    # (PX4: COM_DISARM_LAND) much sooner than an external velocity loop pushing into the ground
    if stats.landing_speed_m_s is not None and obs.t_s - pace.land_t > 2.0 and obs.mode != FlightMode.LAND:
        pace.land_t = obs.t_s
        out.append(ev.Land())
    lt = ctx.timers.landing
    lt.still_since = (lt.still_since if lt.still_since is not None else obs.t_s) if obs.landed else None
    if lt.still_since is not None and obs.t_s - lt.still_since > 3.0 and obs.t_s - pace.disarm_t > 1.0:
        pace.disarm_t = obs.t_s
        out.append(ev.Disarm())


def tick_abort_land(ctx: FlightContext, obs: Observation, out: list[ev.Command]) -> None:
    """The autopilot's LAND until disarmed. After an internal error: the autopilot's HOLD first
    (`_HOLD_BEFORE_LAND_S`), then LAND only where no obstacle is under the hull (else stay in HOLD)."""
    pace = ctx.pacing
    if not obs.armed:
        ctx.fire(ev.Landed(obs.t_s, abs(obs.velocity_m_s[2])))
        return
    if ctx.fsm.abort_kind is AbortKind.INTERNAL_ERROR:
        since = obs.t_s - ctx.fsm.t_phase_s
        if since < _HOLD_BEFORE_LAND_S or not ctx.site.landing_allowed(obs):
            if obs.mode != FlightMode.HOLD and obs.t_s - pace.mode_t > 2.0:
                pace.mode_t = obs.t_s
                out.append(ev.Hold())
            return
    if obs.mode != FlightMode.LAND and obs.t_s - pace.land_t > 2.0:
        pace.land_t = obs.t_s
        out.append(ev.Land())
    if obs.landed and obs.t_s - pace.disarm_t > 3.0:
        pace.disarm_t = obs.t_s
        out.append(ev.Disarm())
