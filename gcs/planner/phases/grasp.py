"""Phase handlers of the grasp after contact: contact, close, lift (and weigh), release (paper Fig. 3).

  contact   force tracking (41) + SMC (40) until steady state -> CLOSE; the load cell unloaded for
            `_CONTACT_LOST_S` (slid off, the hull on the payload) -> back to the approach.
  close     force mode until the membrane reports CLOSED (jammed).
  lift      zeta = 0, climb `lift_height_m`, hover and weigh (load cell): held -> transit with the mass
            as feed-forward; not held -> reopen and retry, then abort; too heavy -> abort.
  release   OPEN over the drop-off, hold until the payload is let go.
Each handler is `tick_<phase>(ctx, obs, out)` with a `GraspContext`; the descent to contact is
`descend.py`, the force-mode tick they share `force_mode.py`.
"""

from __future__ import annotations

import math

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.force import ForceController, GraspVerdict, PayloadWeigher, WeighResult
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.capacity import capacity_problem, note_loaded_hover
from gcs.planner.context import GraspContext
from gcs.planner.fsm import Phase
from gcs.planner.guidance import hold_velocity
from gcs.planner.observation import GRIPPER_CLOSED, GRIPPER_OPEN, Observation
from gcs.planner.phase_state import GraspAttempt
from gcs.planner.phases.force_mode import contact_stats, force_step

__all__ = ["tick_close", "tick_contact", "tick_lift", "tick_release"]

_G0 = STANDARD_GRAVITY_M_S2
_STALL_S = 3.0  # lift: climbing at under a quarter of the commanded speed this long = cannot lift
# contact: the load cell back under the contact threshold this long = the membrane is not on the payload
# (slid off its edge, or the hull sits on it: `px4` seed 6 pressed on nothing for the 30 s timeout)
_CONTACT_LOST_S = 2.0


def tick_contact(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    cmd = force_step(ctx, obs, out)
    if ctx.fsm.phase is not Phase.CONTACT:  # force_step aborted (load-cell fault): one event per tick
        return
    contact_stats(ctx, obs)
    if cmd.fault is not None:
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.INTERNAL_ERROR, f"phase contact: {cmd.fault}"))
    elif cmd.close_gripper:
        out.append(ev.GripperClose())
        ctx.fire(ev.ForceSteady(obs.t_s, obs.force_n))
    elif _contact_lost(ctx.controllers.fc, ctx.grasp, obs.t_s):
        ctx.controllers.load_cell.request()  # climb back, re-tare, a fresh camera fix and another descent
        ctx.descent.look_fix, ctx.grasp.unloaded_since = None, None
        ctx.fire(ev.FunnelLeft(obs.t_s))


def _contact_lost(fc: ForceController, grasp: GraspAttempt, t_s: float) -> bool:
    """The filtered load cell has stayed under the contact threshold for `_CONTACT_LOST_S`."""
    f = fc.filter.value_n
    if f is None or f > fc.contact.threshold_n:
        grasp.unloaded_since = None
        return False
    if grasp.unloaded_since is None:
        grasp.unloaded_since = t_s
    return t_s - grasp.unloaded_since >= _CONTACT_LOST_S


def tick_close(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    cmd = force_step(ctx, obs, out)
    if ctx.fsm.phase is not Phase.CLOSE:  # force_step aborted (load-cell fault)
        return
    contact_stats(ctx, obs)
    if cmd.closed or obs.gripper_state == GRIPPER_CLOSED:
        ctx.fire(ev.Jammed(obs.t_s, obs.beta))
        if math.isnan(ctx.grasp.z_contact_m):
            ctx.grasp.z_contact_m = obs.position_m[2]


def tick_lift(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    g, c = ctx.mission.grasp, ctx.controllers
    lift = ctx.timers.lift
    xy = obs.position_m[:2] if lift.hover_since is None else lift.hold_xy
    z_goal = ctx.grasp.z_contact_m + g.lift_height_m
    if lift.hover_since is None:
        lift.hold_xy = (obs.position_m[0], obs.position_m[1])
        if obs.position_m[2] < z_goal - 0.05:
            out.append(ev.VelocitySetpoint((0.0, 0.0, g.lift_speed_m_s), 0.0))
            _watch_climb(ctx, obs, g.lift_speed_m_s)
            return
        lift.hover_since = obs.t_s
        lift.weigher = PayloadWeigher(c.force_cfg.grasp_min_weight_n, c.force_cfg.weigh_time_s)
        lift.weigher.start(obs.t_s)
    out.append(hold_velocity(obs, (xy[0], xy[1]), z_goal))
    note_loaded_hover(c, obs)
    if lift.weigher is None:
        msg = f"mission {ctx.mission.name!r}: weighing without a weigher"
        raise RuntimeError(msg)
    if c.take_force_sample(obs):
        res = lift.weigher.update(obs.force_t_s, c.load_cell.corrected(obs.force_n))
    else:
        res = lift.weigher.result
    if res.verdict is GraspVerdict.HELD:
        _held(ctx, obs, res.payload_mass_kg)
    elif res.verdict is GraspVerdict.NOT_HELD:
        _not_held(ctx, obs, out, res)


def _held(ctx: GraspContext, obs: Observation, payload_kg: float) -> None:
    """Weighed and held: on to the transit with the mass as feed-forward, unless the airframe cannot carry it."""
    ctx.stats.payload_mass_kg = payload_kg
    too_heavy = capacity_problem(ctx, payload_kg)
    if too_heavy is not None:
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.PAYLOAD_TOO_HEAVY, too_heavy))
        return
    ctx.stats.grasped = True
    ctx.controllers.fc.mass.set_payload(payload_kg)
    ctx.fire(ev.GraspConfirmed(obs.t_s, payload_kg))


def _not_held(ctx: GraspContext, obs: Observation, out: list[ev.Command], res: WeighResult) -> None:
    """Not held: it slipped out under load (too heavy), or it was never grasped (retry, then fail)."""
    g, control = ctx.mission.grasp, ctx.mission.control
    mass = max(-res.mean_force_n / _G0, 0.0) if math.isfinite(res.mean_force_n) else 0.0
    pull = ctx.controllers.low_level.lift_peak_pull_n
    out.append(ev.GripperOpen())
    if pull > 2.0 * ctx.controllers.force_cfg.grasp_min_weight_n:  # it hung on the membrane, then slipped out
        forces = ctx.stats.contact_forces_n
        f_act = sum(forces) / len(forces) if forces else g.nominal_force_n
        hold_n = control.hold_per_activation * f_act
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.PAYLOAD_TOO_HEAVY,
                                  f"phase lift: the payload pulled {pull:.2f} N ({pull / _G0:.3f} kg with the "
                                  f"climb's acceleration) and slipped out; expected holding force {hold_n:.1f} N "
                                  f"(activation {f_act:.2f} N x {control.hold_per_activation:g})"))
        return
    if ctx.controllers.thrust_probe is not None:
        ctx.controllers.thrust_probe.loaded.reset()  # that hover carried nothing: not the loaded point
    if ctx.grasp.number < g.max_attempts:
        ctx.grasp.retry()
        ctx.controllers.load_cell.request()
        ctx.fire(ev.GraspRetry(obs.t_s, mass, ctx.grasp.number))
    else:
        ctx.fire(ev.GraspFailed(obs.t_s, mass, ctx.grasp.number))


def tick_release(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    d = ctx.mission.dropoff
    rel = ctx.timers.release
    if rel.opened_t is None:
        rel.opened_t = obs.t_s
        rel.z_m = obs.position_m[2]
        out.append(ev.GripperOpen())
    out.append(hold_velocity(obs, d.center_m, rel.z_m, vmax=0.2))
    since = obs.t_s - rel.opened_t
    # the payload stands on the ground: leave once it is let go and the membrane is soft again. Decided
    # from measurements only (the gripper's state, the load cell), never the simulator's attachment flag
    weight_n = (ctx.stats.payload_mass_kg or ctx.mission.payload.mass_kg) * _G0
    hanging = math.isfinite(obs.force_n) and obs.force_n < -0.5 * weight_n  # the load cell still carries it
    if not hanging and since >= 1.0 and (obs.gripper_state == GRIPPER_OPEN or since >= 3.0):
        ctx.stats.released_xy_m = (obs.position_m[0], obs.position_m[1])
        if ctx.controllers.force is not None:
            ctx.controllers.force.mass.clear()
        ctx.controllers.load_cell.request()  # the next grasp tares again in hover (the old zero held a payload)
        ctx.fire(ev.Released(obs.t_s))


# ------------------------------------------------------------------------- capacity and authority
def _watch_climb(ctx: GraspContext, obs: Observation, v_cmd: float) -> None:
    """Lift: a climb that does not happen (px4_velocity: the thrust is the autopilot's) is too heavy."""
    ll = ctx.controllers.low_level
    if obs.velocity_m_s[2] >= 0.25 * v_cmd:
        ll.climb_stall_since = None
        return
    if ll.climb_stall_since is None:
        ll.climb_stall_since = obs.t_s
    elif obs.t_s - ll.climb_stall_since > _STALL_S:
        f = ctx.controllers.load_cell.corrected(obs.force_n)
        carried = f" carrying {max(-f, 0.0) / _G0:.3f} kg (load cell)" if math.isfinite(f) else ""
        ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.PAYLOAD_TOO_HEAVY,
                                  f"phase lift: climbing at {obs.velocity_m_s[2]:.2f} m/s for {_STALL_S:.1f} s, "
                                  f"below a quarter of the commanded {v_cmd:.2f} m/s{carried}"))
