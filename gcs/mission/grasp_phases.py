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

from gcs.force import ForceCommand, GraspVerdict, PayloadWeigher
from gcs.mission import events as ev
from gcs.mission.flight_phases import tick_approach
from gcs.mission.guidance import hold_velocity
from gcs.mission.observation import GRIPPER_CLOSED, GRIPPER_OPEN, Observation
from gcs.mission.phase_state import GraspAttempt

if TYPE_CHECKING:
    from gcs.mission.runner import MissionRunner

__all__ = ["tick_close", "tick_contact", "tick_descend", "tick_lift", "tick_release"]

_G0 = 9.80665
_LEAVE_RADIUS_M = 1.0  # descend -> approach when pushed this far (xy) from the payload


def tick_descend(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    target, _ = r.guidance.target(r.perception)
    top = r.m.payload.position_m[2]
    d_xy = math.dist(obs.position_m[:2], target[:2])
    if r.zeta == 0:
        if d_xy > _LEAVE_RADIUS_M:
            r.fire(ev.FunnelLeft(obs.t_s))
            tick_approach(r, obs, out)
            return
        gap = r.membrane_gap(obs, top)
        soft = obs.gripper_state == GRIPPER_OPEN  # a retry waits for the membrane to fluidize again
        if gap < r.m.grasp.engage_height_m and d_xy < r.mpc.config.grasp.funnel_radius_m and soft:
            r.zeta = 1
            r.guidance.yaw_hold = obs.yaw_rad
            r.estimate_at_contact_m = target
            r.fc.reset(obs.t_s)
        else:
            tick_approach(r, obs, out)
            if out and isinstance(out[-1], ev.VelocitySetpoint):  # cap the descent speed
                v = out[-1].velocity_m_s
                cap = 0.3 if gap > 0.3 else 0.15
                out[-1] = ev.VelocitySetpoint((v[0], v[1], max(v[2], -cap)), out[-1].yaw_rate_rad_s)
            return
    cmd = _force_step(r, obs, out)
    _contact_stats(r, obs, settle=False)
    if cmd.contact:
        r.grasp.z_contact_m = obs.position_m[2]
        r.stats.contact_speed_m_s = abs(obs.velocity_m_s[2])
        r.fire(ev.ContactDetected(obs.t_s, obs.force_n, abs(obs.velocity_m_s[2])))


def _force_step(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> ForceCommand:
    """One force-mode tick (zeta = 1): level attitude at the held yaw and the controller's thrust."""
    new = r.take_force_sample(obs)
    cmd = r.fc.step(obs.t_s, obs.force_n if new else None, obs.position_m[2], obs.velocity_m_s[2],
                    beta=obs.beta if math.isfinite(obs.beta) else None,
                    gripper_state=obs.gripper_state if obs.gripper_state >= 0 else None,
                    f_m_t_s=obs.force_t_s if new else None)
    r.force_cmd = cmd
    out.append(ev.AttitudeThrustSetpoint(r.guidance.yaw_hold, cmd.thrust_n, cmd.thrust_norm))
    return cmd


def _contact_stats(r: MissionRunner, obs: Observation, settle: bool = True) -> None:
    f = obs.force_n
    if not math.isfinite(f):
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
    _contact_stats(r, obs)
    if cmd.fault is not None:
        r.fire(ev.PhaseTimeout(obs.t_s, f"contact ({cmd.fault})", 0.0))
    elif cmd.close_gripper:
        out.append(ev.GripperClose())
        r.fire(ev.ForceSteady(obs.t_s, obs.force_n))


def tick_close(r: MissionRunner, obs: Observation, out: list[ev.Command]) -> None:
    cmd = _force_step(r, obs, out)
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
            return
        lift.hover_since = obs.t_s
        lift.weigher = PayloadWeigher(r.force_cfg.grasp_min_weight_n, r.force_cfg.weigh_time_s)
        lift.weigher.start(obs.t_s)
    out.append(hold_velocity(obs, (xy[0], xy[1]), z_goal))
    if lift.weigher is None:
        msg = f"mission {r.m.name!r}: weighing without a weigher"
        raise RuntimeError(msg)
    if r.take_force_sample(obs):
        res = lift.weigher.update(obs.force_t_s, obs.force_n)
    else:
        res = lift.weigher.result
    if res.verdict is GraspVerdict.HELD:
        r.stats.grasped = True
        r.stats.payload_mass_kg = res.payload_mass_kg
        r.fc.mass.set_payload(res.payload_mass_kg)
        r.fire(ev.GraspConfirmed(obs.t_s, res.payload_mass_kg))
    elif res.verdict is GraspVerdict.NOT_HELD:
        mass = max(-res.mean_force_n / _G0, 0.0) if math.isfinite(res.mean_force_n) else 0.0
        out.append(ev.GripperOpen())
        if r.attempt < g.max_attempts:
            r.attempt += 1
            r.grasp = GraspAttempt()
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
    # the payload stands on the ground: leave once it is let go and the membrane is soft again
    if not obs.payload_attached and since >= 1.0 and (obs.gripper_state == GRIPPER_OPEN or since >= 3.0):
        r.stats.released_xy_m = (obs.position_m[0], obs.position_m[1])
        if r.force is not None:
            r.force.mass.clear()
        r.fire(ev.Released(obs.t_s))

