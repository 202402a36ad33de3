"""The GCS's low-level controller (paper Fig. 3): one xy cascade and the SMC (40) for every phase it flies.

  force mode (zeta = 1, always)   the force controller's u_T, and the xy cascade holding the xy of the
                                  moment force mode started (the camera's payload estimate).
  `control.low_level: paper`      every VelocitySetpoint of trajectory mode (zeta = 0) is flown here as
                                  attitude + thrust: SMC velocity law (40) (c = 0) on the MPC's v_z with
                                  the payload's weight as feed-forward (the live load cell until the weigh
                                  step, then the weighed mass), and the xy cascade's velocity loop on v_xy.
  `px4_velocity`                  trajectory mode stays the autopilot's velocity loop, except the lift:
                                  the climb with the unweighed payload and the weigh hover are flown here
                                  in both modes (the autopilot's loop knows nothing of the payload and
                                  needs ~10 s of integral to carry 0.45 kg; (40)'s f_m term carries it now).
Thrust saturation is watched in every phase the GCS commands thrust: `saturated_for_s` says how long
the normalised command has sat at a limit.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from aerocommon import frames
from gcs.control import XyCascade
from gcs.planner import events as ev
from gcs.planner.observation import Observation

if TYPE_CHECKING:
    from gcs.force import ForceController
    from gcs.mission.schema import Control

__all__ = ["LowLevel"]

_SLEW_DECEL_M_S2 = 0.1  # the slewed hold point brakes at this to its stop [m/s^2]
# The xy cascade's gains are tuned for a GCS beside the vehicle: the loop's delay is then the autopilot's
# attitude response (~0.15 s) and ~10 ms of link. Over a slow link the gains shrink so that gain x delay
# stays what it was (a 40 ms + 40 ms link turned the hover into a +-15 cm, 0.5 m/s limit cycle, campaign
# seed 1020); the integral gain with the square, as its phase lag grows with both.
_ATTITUDE_LAG_S = 0.15
_TUNED_DELAY_S = 0.01


class LowLevel:
    """Sans-IO: ``force_setpoint`` in force mode, ``fly`` over a tick's commands (paper mode)."""

    def __init__(self, config: Control) -> None:
        self.config = config
        self.xy = XyCascade(config.xy)
        self.paper = config.low_level == "paper"
        self.hold_xy: tuple[float, float] | None = None
        self._ref_xy: tuple[float, float] | None = None  # force mode: the slewed hold point the cascade flies
        self._ref_t_s: float | None = None
        self._mode: str = ""           # "force" / "velocity": the cascade is reset on a change
        self._yaw_ref: float | None = None
        self._t_s: float | None = None
        self._sat_since: float | None = None
        self.saturated_for_s = 0.0
        self.last_thrust_n = math.nan
        self.climb_stall_since: float | None = None  # lift: since when the climb is not happening
        self.lift_peak_pull_n = 0.0  # lift: the largest payload pull the load cell read [N]

    def set_loop_delay(self, delay_s: float) -> None:
        """The link's round trip [s] (TIMESYNC's minimum): detune the xy cascade for it (see `_ATTITUDE_LAG_S`)."""
        f = min(1.0, (_ATTITUDE_LAG_S + _TUNED_DELAY_S) / (_ATTITUDE_LAG_S + max(delay_s, 0.0)))
        c = self.config.xy
        self.xy.config = c.model_copy(update={"k_p_pos": c.k_p_pos * f, "k_p_vel": c.k_p_vel * f,
                                              "k_i_vel": c.k_i_vel * f * f})

    def _enter(self, mode: str, obs: Observation) -> None:
        if mode != self._mode:
            # keep the wind estimate (integral) across the switch: the wind did not change. Coming from
            # the autopilot's velocity loop, its tilt is the estimate: the horizontal acceleration
            # g0 (z_x, z_y) / z_z of the body's up axis
            seed = (self.xy.integral[0], self.xy.integral[1])
            if self._mode == "":
                up = frames.quat_to_rotation(obs.q_wxyz)[:, 2]
                if up[2] > 0.5:
                    lim = self.config.xy.i_limit_m_s2
                    seed = (min(max(self.xy.g0 * up[0] / up[2], -lim), lim),
                            min(max(self.xy.g0 * up[1] / up[2], -lim), lim))
            self.xy.reset(seed)
            self._mode = mode
            self._yaw_ref = None
            self._ref_xy = None

    def _watch(self, t_s: float, saturated: bool, thrust_n: float) -> None:
        self.last_thrust_n = thrust_n
        if not saturated:
            self._sat_since, self.saturated_for_s = None, 0.0
            return
        if self._sat_since is None:
            self._sat_since = t_s
        self.saturated_for_s = t_s - self._sat_since

    def force_setpoint(self, obs: Observation, fc: ForceController, thrust_n: float,
                       yaw_rad: float) -> ev.AttitudeThrustSetpoint:
        """Force mode: u_T from the force controller, tilt from the xy cascade holding `hold_xy`."""
        self._enter("force", obs)
        hold = self.hold_xy if self.hold_xy is not None else (obs.position_m[0], obs.position_m[1])
        self.hold_xy = hold
        ref, v_ff = self._slew(obs.t_s, hold)
        tilt = self.xy.step(obs.t_s, obs.position_m[:2], obs.velocity_m_s[:2], yaw_rad, position_ref_m=ref,
                            velocity_ref_m_s=v_ff, integrate=v_ff == (0.0, 0.0), in_contact=fc.contact.in_contact)
        return self._setpoint(obs.t_s, fc, thrust_n * tilt.thrust_scale, yaw_rad, tilt.roll_rad, tilt.pitch_rad)

    def _slew(self, t_s: float, hold: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
        """The reference moves to a new hold point at `ref_slew_m_s` (with that speed fed forward): a jump
        of the hold (a new camera fix, a look point) would swing the stiff cascade through it, and the
        final descent may start while it swings (measured: 0.13 m/s sideways at contact, bounce to 7 N)."""
        if self._ref_xy is None or self._ref_t_s is None:
            self._ref_xy, self._ref_t_s = hold, t_s
            return hold, (0.0, 0.0)
        dt = min(max(t_s - self._ref_t_s, 0.0), 0.1)
        self._ref_t_s = t_s
        dx, dy = hold[0] - self._ref_xy[0], hold[1] - self._ref_xy[1]
        d = math.hypot(dx, dy)
        v = min(self.config.xy.ref_slew_m_s, math.sqrt(2.0 * _SLEW_DECEL_M_S2 * d))  # and brake to a stop
        step = v * dt
        if d <= max(step, 1e-4) or dt <= 0.0:
            self._ref_xy = hold
            return hold, (0.0, 0.0)
        self._ref_xy = (self._ref_xy[0] + dx * step / d, self._ref_xy[1] + dy * step / d)
        return self._ref_xy, (v * dx / d, v * dy / d)

    def fly(self, obs: Observation, fc: ForceController, out: list[ev.Command], f_payload_n: float,
            always: bool = False) -> None:
        """Paper mode (or `always`): replace the VelocitySetpoint in `out` by attitude + thrust (in place).

        f_payload_n: the load-cell force to feed forward in (40) (compression positive, so a hanging
        payload is negative); 0 once the weighed mass is in `fc.mass`.
        """
        if not (self.paper or always):
            if any(isinstance(c, ev.VelocitySetpoint) for c in out):
                self._mode = ""  # the autopilot flies: the next force mode seeds from its tilt
            return
        for i, c in enumerate(out):
            if isinstance(c, ev.VelocitySetpoint):
                out[i] = self._from_velocity(obs, fc, c, f_payload_n)

    def _from_velocity(self, obs: Observation, fc: ForceController, c: ev.VelocitySetpoint,
                       f_payload_n: float) -> ev.AttitudeThrustSetpoint:
        self._enter("velocity", obs)
        dt = 0.0 if self._t_s is None else min(max(obs.t_s - self._t_s, 0.0), 0.1)
        self._t_s = obs.t_s
        if self._yaw_ref is None or abs(math.remainder(self._yaw_ref - obs.yaw_rad, math.tau)) > 0.5:
            self._yaw_ref = obs.yaw_rad
        self._yaw_ref = math.remainder(self._yaw_ref + c.yaw_rate_rad_s * dt, math.tau)
        v = c.velocity_m_s
        smc = fc.smc.velocity(v[2], obs.velocity_m_s[2], f_payload_n, fc.mass.mass_kg)  # (40) with c = 0
        tilt = self.xy.step(obs.t_s, obs.position_m[:2], obs.velocity_m_s[:2], self._yaw_ref,
                            velocity_ref_m_s=(v[0], v[1]))
        return self._setpoint(obs.t_s, fc, smc.thrust_n * tilt.thrust_scale, self._yaw_ref,
                              tilt.roll_rad, tilt.pitch_rad)

    def _setpoint(self, t_s: float, fc: ForceController, thrust_n: float, yaw: float, roll: float,
                  pitch: float) -> ev.AttitudeThrustSetpoint:
        norm = fc.mapping.normalise(thrust_n)
        self._watch(t_s, norm.saturated > 0, thrust_n)
        return ev.AttitudeThrustSetpoint(yaw, thrust_n, norm.thrust, roll_rad=roll, pitch_rad=pitch)
