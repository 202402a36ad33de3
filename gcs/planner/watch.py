"""The runner's watch before each phase handler: yield to the pilot and the autopilot, phase-group timeouts.

A mode change the planner did not command (DESIGN.md "yields to the pilot") ends our control at once
(`gcs.planner.yielding.mode_yield`, shared with `aerograsp identify`): who did it is decided from the
link's evidence (`Supervision.attribute`, gcs.planner.attribution: a foreign command, RC input, a link
gap, the autopilot's words), else a pilot mode is a takeover and anything else the autopilot's failsafe.
It counts from the first commanded mode or arm on (take-off included); the FSM then ends the mission
without a command, so nothing re-arms, re-requests a mode or spams LAND. Each group of phases has one timeout
(`mission.timeouts`); the timeout's reason names what the phase had reached (`progress_note`).
"""

from __future__ import annotations

import math

from gcs.planner import events as ev
from gcs.planner.context import GraspContext
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation
from gcs.planner.phase_state import Supervision
from gcs.planner.yielding import mode_yield

__all__ = ["EXTERNAL_PHASES", "progress_note", "watch"]

P = Phase
# phases flown under external control (PX4 OFFBOARD): leaving it there is the autopilot's failsafe
EXTERNAL_PHASES = frozenset({P.APPROACH, P.DESCEND, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RELEASE, P.RETURN,
                             P.LAND})


def watch(ctx: GraspContext, sv: Supervision, obs: Observation) -> None:
    """Fire the yield (PilotTakeover / FailsafeEngaged) or the timeout this observation shows, if any."""
    phase = ctx.fsm.phase
    if sv.external_seen and not obs.armed and phase in EXTERNAL_PHASES - {P.LAND}:
        ctx.fire(ev.FailsafeEngaged(obs.t_s, "DISARMED"))  # disarmed in the air: crash or kill switch
        return
    if (takeover := mode_yield(sv, obs.t_s, obs.mode, obs.armed)) is not None:
        ctx.fire(takeover)
        return
    if sv.in_control and not obs.armed and sv.armed_seen and phase is P.TAKEOFF:
        ctx.fire(ev.FailsafeEngaged(obs.t_s, "DISARMED"))  # disarmed during take-off: never re-arm
        return
    sv.armed_seen = sv.armed_seen or obs.armed
    to = ctx.mission.timeouts
    limits = {P.PREFLIGHT: to.preflight_s, P.TAKEOFF: to.takeoff_s, P.APPROACH: to.approach_s,
              P.DESCEND: to.approach_s, P.CONTACT: to.contact_s, P.CLOSE: to.contact_s, P.LIFT: to.contact_s,
              P.TRANSIT: to.transit_s, P.RELEASE: to.transit_s, P.RETURN: to.transit_s, P.LAND: to.land_s,
              P.ABORT_LAND: to.land_s}
    limit = limits.get(phase)
    if limit is not None and obs.t_s - sv.group_start_t > limit:
        ctx.fire(ev.PhaseTimeout(obs.t_s, phase.value + progress_note(ctx, obs), limit))


def progress_note(ctx: GraspContext, obs: Observation) -> str:
    """What a phase had reached when it timed out (for aborted_reason): the measured values."""
    m, phase = ctx.mission, ctx.fsm.phase
    top = m.payload.position_m[2]
    if phase in (P.DESCEND, P.APPROACH):
        target, _ = ctx.guidance.target(ctx.perception)
        return (f" (membrane {ctx.site.membrane_gap(obs, top):.2f} m above the payload top, "
                f"{math.dist(obs.position_m[:2], target[:2]):.2f} m from it in xy; engage below "
                f"{m.grasp.engage_height_m:.2f} m within {ctx.guidance.mpc.config.grasp.funnel_radius_m:.2f} m)")
    if phase in (P.CONTACT, P.CLOSE):
        f = ctx.controllers.load_cell.corrected(obs.force_n)
        return f" (force {f:.2f} N of {m.grasp.nominal_force_n:.2f} N, gripper state {obs.gripper_state})"
    if phase is P.LIFT:
        z_goal = ctx.grasp.z_contact_m + m.grasp.lift_height_m
        return f" (altitude {obs.position_m[2]:.2f} m of {z_goal:.2f} m)"
    return ""
