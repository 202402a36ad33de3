"""What runs after every phase handler once preflight passed: the GCS's low level and its saturation watch.

In trajectory mode (zeta = 0) the low level (`gcs.planner.low_level`) flies the handler's velocity
setpoint as attitude + thrust where the mission asks for it (`control.low_level: paper`, and the lift
in every mode), with the load cell's hanging payload as (40)'s feed-forward; in every phase where the
GCS commands thrust, a command held at a thrust limit longer than `control.saturation_time_s` aborts.
"""

from __future__ import annotations

import math

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.context import GraspContext
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation

__all__ = ["low_level_tick"]

_CARRYING = (Phase.CLOSE, Phase.LIFT, Phase.TRANSIT, Phase.RELEASE)  # saturated here: the payload is too heavy


def low_level_tick(ctx: GraspContext, obs: Observation, out: list[ev.Command]) -> None:
    """After the phase handler: fly trajectory mode as attitude + thrust (`paper`), watch saturation."""
    c = ctx.controllers
    if c.force is None or ctx.fsm.terminal:
        return
    fc, ll, lc, phase = c.force, c.low_level, c.load_cell, ctx.fsm.phase
    if phase is Phase.LIFT and math.isfinite(obs.force_n):
        ll.lift_peak_pull_n = max(ll.lift_peak_pull_n, -lc.corrected(obs.force_n))
    elif phase is not Phase.LIFT:
        ll.lift_peak_pull_n = 0.0
    if ctx.mode.zeta == 0:
        ll.hold_xy = None  # the next force mode holds where it starts
        if phase is Phase.LIFT and not ctx.stats.grasped and math.isfinite(obs.force_n):
            f_ff = lc.corrected(obs.force_n)  # (40)'s f_m: the hanging payload before it is weighed
        elif phase is Phase.RELEASE and math.isfinite(obs.force_n):
            f_ff = lc.corrected(obs.force_n) + fc.mass.payload_mass_kg * STANDARD_GRAVITY_M_S2  # ground takes the load
        else:
            f_ff = 0.0
        if phase not in (Phase.LAND, Phase.ABORT_LAND, Phase.TAKEOFF):  # the autopilot's land detector decides
            ll.fly(obs, fc, out, f_ff, always=phase is Phase.LIFT)
        if not any(isinstance(cmd, ev.AttitudeThrustSetpoint) for cmd in out):
            ll.saturated_for_s = 0.0
    limit = ctx.mission.control.saturation_time_s
    if ll.saturated_for_s > limit and phase is not Phase.ABORT_LAND:
        carrying = phase in _CARRYING and ctx.dry_run is None  # a dry run carries nothing
        kind = AbortKind.PAYLOAD_TOO_HEAVY if carrying else AbortKind.INTERNAL_ERROR
        ctx.fire(ev.LimitExceeded(obs.t_s, kind, f"phase {phase.value}: thrust {ll.last_thrust_n:.1f} N asked, "
                                  f"limit {fc.mapping.thrust_max_n:.1f} N, saturated for {ll.saturated_for_s:.1f} s "
                                  f"(limit {limit:.1f} s)"))
