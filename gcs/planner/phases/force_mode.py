"""One tick of force mode (zeta = 1), shared by the descend, contact and close handlers.

`force_step` runs the force controller (force tracker (41) feeding the SMC (40)) on the tared load
cell and the low-passed altitude, and the low level's xy hold for the tilt; `contact_stats` adds the
tick's contact force to the run's statistics (the peak always, the mean once the force settled).
"""

from __future__ import annotations

import math

from gcs.force import ForceCommand
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.context import GraspContext
from gcs.planner.estimate_filter import xy_low_passed
from gcs.planner.observation import Observation

__all__ = ["contact_stats", "force_step"]


def force_step(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> ForceCommand:
    """One force-mode tick: the controller's thrust (on the tared reading), the xy hold's tilt."""
    c = ctx.controllers
    fc, lc, lp = c.fc, c.load_cell, c.estimate_lp
    new = c.take_force_sample(obs)
    lp.update(obs)
    f: float | None = None
    if new and math.isfinite(obs.force_n):  # (NaN goes to the controller: its own FAULT path)
        use, fault = lc.check(obs.force_n)
        f = lc.corrected(obs.force_n) if use else None
        if fault is not None:
            f = math.nan  # the controller holds its altitude (FAULT) for this tick
            # the GCS works, its sensor does not: the grasp cannot be force-controlled (DESIGN.md's kinds)
            ctx.fire(ev.LimitExceeded(obs.t_s, AbortKind.GRASP_FAILED,
                                      f"phase {ctx.fsm.phase.value}: load cell implausible: {fault} "
                                      "(sensor fault; no force control without it)"))
        new = use or fault is not None
    elif new:
        f = obs.force_n
    cmd = fc.step(obs.t_s, f, lp.z_m, lp.vz_m_s,
                  beta=obs.beta if math.isfinite(obs.beta) else None,
                  gripper_state=obs.gripper_state if obs.gripper_state >= 0 else None,
                  f_m_t_s=obs.force_t_s if new else None)
    ctx.mode.force_cmd = cmd
    out.append(c.low_level.force_setpoint(xy_low_passed(obs, lp), fc, cmd.thrust_n, ctx.guidance.yaw_hold))
    return cmd


def contact_stats(ctx: GraspContext, obs: Observation, settle: bool = True) -> None:
    """The contact force of this tick into the statistics (`settle`: the settled window's mean too)."""
    lc, stats = ctx.controllers.load_cell, ctx.stats
    f = lc.corrected(obs.force_n)
    if not math.isfinite(f) or lc.implausible(obs.force_n) is not None:  # not a contact force
        return
    peak = stats.contact_force_peak_n
    stats.contact_force_peak_n = f if peak is None else max(peak, f)
    if not settle:
        return
    nominal = ctx.mission.grasp.nominal_force_n
    if not ctx.grasp.settled and abs(f - nominal) < 0.1 * nominal:
        ctx.grasp.settled = True
    if ctx.grasp.settled:
        stats.contact_forces_n.append(f)
