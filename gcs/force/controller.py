"""ForceController: contact -> force tracking (41)+(40) -> CLOSE at steady state -> jamming.

Theory of operation (one ``step`` per load-cell sample, 100 Hz, on vehicle time):

  APPROACH  descend at approach_speed (SMC velocity law, (40) with c = 0; right after a hover it
            flies on the thrust that hover took, within 5 % of m g0) until Remark 2's contact test
            fires; the contact altitude z_c becomes the origin of the penetration x = z_c - z.
  TRACKING  x_r from (41), z_r = z_c - x_r, u_T from (40). CLOSE once steady (|e_f| < c_e1 and
            |de_f/dt| < c_e2 for steady_hold_s, or steady on average over steady_window_s in gusts;
            not before min_contact_s).
  JAMMING   keep tracking while the membrane shrinks. Anticipation: beta announces the shrinkage,
            so x_r gets shrink_feedforward_m * (beta_0 - beta) added, faded by stiffness_ref / k_est
            (k_est measured online) so it stops once the jammed filler carries the load.
  JAMMED    the gripper reported CLOSED (``closed`` in the command); tracking goes on until the
            mission leaves force mode.
  FAULT     NaN or stale load cell: hold the altitude of the fault instant with the last valid force
            as feed-forward, never send CLOSE from here; ``fault`` says why. Left only by ``reset``.

``hold`` is the off-contact altitude hold (after lift, or with no contact), using the payload-mass
feed-forward instead of the load-cell term.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from gcs.force.config import ForceControlConfig, ThrustMapConfig
from gcs.force.contact import ContactDetector, ForceFilter, LoadCellMonitor
from gcs.force.grasp import SteadyStateDetector, WindowedSteadyDetector
from gcs.force.smc import SlidingModeAltitude, SmcOutput
from gcs.force.thrust import MassFeedForward, ThrustMapping
from gcs.force.tracker import ForceTracker, StiffnessEstimator

__all__ = ["ForceCommand", "ForceController", "ForcePhase"]

_GRIPPER_CLOSED = 2   # UG_GRIPPER_STATE_CLOSED / hil_sim.physics.gripper.GripperState.CLOSED


class ForcePhase(StrEnum):
    """Where force mode is (module docstring); HOLD only labels the commands of ``hold``."""

    APPROACH = "approach"
    TRACKING = "tracking"
    JAMMING = "jamming"
    JAMMED = "jammed"
    HOLD = "hold"
    FAULT = "fault"


@dataclass(frozen=True, slots=True)
class ForceCommand:
    """One tick's output: the thrust to send, the close decision and the diagnostics the log keeps."""

    t_s: float
    thrust_n: float            # cumulative thrust u_T [N]
    thrust_norm: float         # u_T mapped for SET_ATTITUDE_TARGET (level, held yaw)
    close_gripper: bool        # CLOSE has been decided (stays True once sent)
    phase: ForcePhase
    contact: bool              # Remark 2 contact detected
    closed: bool               # the gripper reported CLOSED after our CLOSE
    e_f_n: float               # force error f_nominal - f_m (NaN when unknown)
    z_ref_m: float             # altitude reference (ENU) [m] (NaN in APPROACH)
    s_m_s: float               # sliding variable [m/s]
    stiffness_n_m: float       # online contact-stiffness estimate [N/m]
    fault: str | None          # why force mode stopped (FAULT), else None


_HOVER_TAU_S = 0.5    # low-pass of the hold's thrust; a hover this long counts for the approach's bias [s]
_HOVER_GAP_S = 0.5    # ... if the approach starts within this of the last hold tick [s]
_HOVER_BIAS_MAX = 0.05  # ... and at most this fraction of m g0 (~0.1 m/s of speed: an odd hover learns nothing wild)


class ForceController:
    """Sans-IO force-control unit; see the module docstring for the phases."""

    def __init__(self, config: ForceControlConfig | None = None,
                 thrust_map: ThrustMapConfig | None = None) -> None:
        self.config = cfg = config if config is not None else ForceControlConfig()
        self.mapping = ThrustMapping(thrust_map or ThrustMapConfig(empty_mass_kg=cfg.empty_mass_kg),
                                     cfg.g0_m_s2)
        t_min = max(cfg.thrust_min_n, self.mapping.thrust_min_n)
        t_max = min(cfg.thrust_max_n, self.mapping.thrust_max_n)
        self.smc = SlidingModeAltitude(cfg.c, cfg.eta, cfg.epsilon, cfg.switching, cfg.g0_m_s2, t_min, t_max)
        self.tracker = ForceTracker(cfg.k_p, cfg.k_i, cfg.z_ref_min_m, cfg.z_ref_max_m)
        self.stiffness = StiffnessEstimator(cfg.stiffness_window, cfg.stiffness_ref_n_m)
        self.monitor = LoadCellMonitor(cfg.stale_timeout_s)
        self.filter = ForceFilter(cfg.force_filter_tau_s)
        self.contact = ContactDetector(cfg.contact_threshold_n)
        self.steady = SteadyStateDetector(cfg.c_e1_n, cfg.c_e2_n_s, cfg.steady_hold_s)
        self.steady_avg = WindowedSteadyDetector(cfg.c_e1_n, cfg.steady_window_std_n, cfg.steady_window_s)
        self.steady_patient = WindowedSteadyDetector(cfg.steady_patience_mean_n, cfg.steady_patience_std_n,
                                                     cfg.steady_patience_window_s)
        self.mass = MassFeedForward(cfg.empty_mass_kg)
        # the hold's thrust, low-passed: what hovering really takes (wind, thrust-model error)
        self._hover_u_n: float | None = None
        self._hover_t_s = -math.inf      # last hold tick
        self._hover_since_s = -math.inf  # first hold tick of the current hover
        self.approach_bias_n = 0.0
        self.reset(0.0)

    # -- lifecycle -------------------------------------------------------------------------------
    def reset(self, t_s: float) -> None:
        """Enter force mode at ``t_s`` (APPROACH). Payload mass is kept (use ``mass``)."""
        self.phase = ForcePhase.APPROACH
        self.fault: str | None = None
        self.close_sent = False
        self.closed = False
        self.z_contact_m = math.nan
        self.z_hold_m = math.nan
        self._t_last_s: float | None = None
        self._sat = 0
        self._f_n = math.nan              # latest valid sample
        self._beta_at_close: float | None = None
        self._x_ff_m = 0.0
        self._beta_prev: float | None = None
        self._jam_w_n: float | None = None  # the direct law's integrator (None: not entered yet)
        self.tracker.reset()
        self.stiffness.reset(self.config.stiffness_ref_n_m)
        self.monitor = LoadCellMonitor(self.config.stale_timeout_s)
        self.monitor.reset(t_s)
        self.filter.reset()
        self.contact.reset()
        self.steady.reset()
        self.steady_avg.reset()
        self.steady_patient.reset()
        # APPROACH right after a hover: fly (40)'s velocity law on the thrust that hover took, not on
        # m g0. The law has no integral (gain m eta/epsilon ~ 9 N per m/s), so a 0.4 N gap between model
        # and need (gusts, thrust map) was 0.04 m/s of extra contact speed and ~1.5 N of impact peak
        recent = t_s - self._hover_t_s < _HOVER_GAP_S and self._hover_t_s - self._hover_since_s >= _HOVER_TAU_S
        weight = self.mass.mass_kg * self.config.g0_m_s2
        bias = self._hover_u_n - weight if recent and self._hover_u_n is not None else 0.0
        cap = _HOVER_BIAS_MAX * weight
        self.approach_bias_n = min(max(bias, -cap), cap)

    # -- the step --------------------------------------------------------------------------------
    def step(self, t_s: float, f_m_n: float | None, z_m: float, vz_m_s: float, *,
             beta: float | None = None, gripper_state: int | None = None,
             f_m_t_s: float | None = None) -> ForceCommand:
        """One control tick.

        Args:
            t_s: vehicle time [s].
            f_m_n: load-cell force [N], compression positive; None when no new sample arrived.
            z_m, vz_m_s: altitude (ENU, up) [m] and vertical speed [m/s].
            beta, gripper_state: from the gripper status (UG_GRIPPER_STATUS), when available.
            f_m_t_s: the sample's own time stamp (defaults to ``t_s``).
        Returns:
            ForceCommand (thrust in N and normalised, close flag, phase, diagnostics, fault).
        """
        cfg = self.config
        dt = 0.0 if self._t_last_s is None else max(t_s - self._t_last_s, 0.0)
        self._t_last_s = t_s
        self._take_sample(t_s if f_m_t_s is None else f_m_t_s, f_m_n, gripper_state)
        self._check_health(t_s, z_m, vz_m_s)
        if self.phase is ForcePhase.FAULT:
            return self._fault_command(t_s, z_m, vz_m_s)

        f = self._f_n if math.isfinite(self._f_n) else 0.0
        f_lp = self.filter.value_n if self.filter.value_n is not None else f
        if self.phase is ForcePhase.APPROACH:
            if self.filter.value_n is not None and self.contact.update(t_s, f_lp, self.filter.rate_n_s):
                self.z_contact_m = z_m  # origin of the penetration x = z_c - z
                self.phase = ForcePhase.TRACKING
            else:
                out = self.smc.velocity(-cfg.approach_speed_m_s, vz_m_s, f - self.approach_bias_n,
                                        self.mass.mass_kg)
                return self._command(t_s, out, math.nan, math.nan)

        # force tracking (41) -> altitude reference -> SMC (40)
        e_f = cfg.nominal_force_n - f
        k_est = self.stiffness.update(self.z_contact_m - z_m, f) if f_m_n is not None else self.stiffness.k_n_m
        fade = min(1.0, cfg.stiffness_ref_n_m / k_est)
        # the lowest reference bounds the whole penetration x_r + x_ff, not x_r alone: otherwise the shrink
        # feed-forward plus an estimate that drifted since contact leave the PI unable to lift off a 14 N push
        self.tracker.x_min_m = cfg.z_ref_min_m - self._x_ff_m
        x_r = self.tracker.step(dt, e_f, fade if cfg.stiffness_gain_scheduling else 1.0, self._sat)
        vz_ff = self._shrink_feedforward(dt, beta, fade, f_lp)
        z_ref = self.z_contact_m - (x_r + self._x_ff_m)
        out = self.smc.position(z_ref, z_m, vz_m_s, f, self.mass.mass_kg, vz_ff if cfg.feedforward_rate else 0.0)
        if cfg.contact_law == "direct" or (self.close_sent and cfg.contact_law == "direct_after_close"):
            out = self._direct(dt, f, e_f, vz_m_s, out)
        self._advance_close(t_s, f_lp, f_m_n is not None, beta)
        return self._command(t_s, out, e_f, z_ref, k_est)

    def hold(self, t_s: float, z_ref_m: float, z_m: float, vz_m_s: float,
             vz_ref_m_s: float = 0.0) -> ForceCommand:
        """Off-contact altitude hold with the payload-mass feed-forward (no load-cell term).

        Does not change the force-mode phase; the command's phase reads HOLD.
        """
        out = self.smc.position(z_ref_m, z_m, vz_m_s, 0.0, self.mass.mass_kg, vz_ref_m_s)
        dt = t_s - self._hover_t_s
        if dt > _HOVER_GAP_S or self._hover_u_n is None:  # a new hover
            self._hover_u_n, self._hover_since_s = out.thrust_n, t_s
        elif dt > 0.0 and not out.saturated:
            self._hover_u_n += (1.0 - math.exp(-dt / _HOVER_TAU_S)) * (out.thrust_n - self._hover_u_n)
        self._hover_t_s = t_s
        return self._command(t_s, out, math.nan, z_ref_m, phase=ForcePhase.HOLD)

    # -- helpers ---------------------------------------------------------------------------------
    def _take_sample(self, sample_t_s: float, f_m_n: float | None, gripper_state: int | None) -> None:
        """Feed a new load-cell sample (if any) to the monitor and filter; note the gripper's CLOSED."""
        if f_m_n is not None:
            self.monitor.sample(sample_t_s, f_m_n)
            if math.isfinite(f_m_n):
                self._f_n = f_m_n
                self.filter.update(sample_t_s, f_m_n)
        if gripper_state is not None and self.close_sent and int(gripper_state) == _GRIPPER_CLOSED:
            self.closed = True

    def _check_health(self, t_s: float, z_m: float, vz_m_s: float) -> None:
        """Enter FAULT on a non-finite vehicle state or an unhealthy (NaN, stale) load cell."""
        if not (math.isfinite(z_m) and math.isfinite(vz_m_s)):
            self._enter_fault(t_s, z_m, f"vehicle state not finite (z = {z_m!r}, vz = {vz_m_s!r})")
        elif self.phase is not ForcePhase.FAULT:
            reason = self.monitor.check(t_s)
            if reason is not None:
                self._enter_fault(t_s, z_m, reason)

    def _shrink_feedforward(self, dt: float, beta: float | None, fade: float, f_lp: float) -> float:
        """After CLOSE, add the penetration the membrane's shrinkage announces (beta falling) to
        ``_x_ff_m``; returns the reference rate dz_r/dt it implies [m/s] (0 when none)."""
        cfg = self.config
        vz_ff = 0.0
        if beta is not None and math.isfinite(beta) and self.close_sent:
            if self._beta_prev is not None and beta < self._beta_prev:
                ff_scale = fade if cfg.feedforward_fade_by_stiffness else 1.0
                ff_scale *= min(1.0, max(0.0, 1.0 - (f_lp - cfg.nominal_force_n) / cfg.feedforward_gate_n))
                dx_ff = cfg.shrink_feedforward_m * (self._beta_prev - beta) * ff_scale
                self._x_ff_m += dx_ff
                vz_ff = -dx_ff / dt if dt > 0.0 else 0.0
            self._beta_prev = beta
        return vz_ff

    def _advance_close(self, t_s: float, f_lp: float, new_sample: bool, beta: float | None) -> None:
        """TRACKING -> JAMMING once steady (not before min_contact_s); JAMMING -> JAMMED once CLOSED."""
        cfg = self.config
        if self.phase is ForcePhase.TRACKING and self.contact.contact_t_s is not None:
            steady = self.steady.update(t_s, cfg.nominal_force_n - f_lp, -self.filter.rate_n_s)
            if new_sample and cfg.steady_window_s > 0.0:
                steady = self.steady_avg.update(t_s, cfg.nominal_force_n - f_lp) or steady
            if new_sample and cfg.steady_patience_s > 0.0:
                patient = self.steady_patient.update(t_s, cfg.nominal_force_n - f_lp)
                steady = steady or (patient and t_s - self.contact.contact_t_s >= cfg.steady_patience_s)
            if steady and t_s - self.contact.contact_t_s >= cfg.min_contact_s:
                self.close_sent = True
                self.phase = ForcePhase.JAMMING
                self._beta_prev = beta if beta is not None and math.isfinite(beta) else None
        if self.phase is ForcePhase.JAMMING and self.closed:
            self.phase = ForcePhase.JAMMED

    def _direct(self, dt: float, f: float, e_f: float, vz_m_s: float, position_law: SmcOutput) -> SmcOutput:
        """Direct force control in contact: u = m g0 - lambda f - (1 - lambda) f_ref - w - m d v_z,
        w' = k_i (f_ref - f) (`contact_law` in the config says why).

        Entered bumplessly (w starts where the position law's thrust was); w stops while the thrust is
        clamped in the direction the error asks for.
        """
        cfg, m = self.config, self.mass.mass_kg
        lam = cfg.jam_cancel
        base = m * cfg.g0_m_s2 - lam * f - (1.0 - lam) * cfg.nominal_force_n - m * cfg.jam_damping * vz_m_s
        if self._jam_w_n is None:
            self._jam_w_n = base - position_law.thrust_n
        out = self.smc.clamp(base - self._jam_w_n, e_f)
        # e_f > 0 asks for less thrust: blocked at the minimum; e_f < 0 at the maximum
        if not ((e_f > 0.0 and out.saturated < 0) or (e_f < 0.0 and out.saturated > 0)):
            self._jam_w_n += cfg.jam_k_i * e_f * dt
        return out

    def _enter_fault(self, t_s: float, z_m: float, reason: str) -> None:
        self.phase = ForcePhase.FAULT
        self.fault = f"force mode stopped: {reason}"
        self.z_hold_m = z_m if math.isfinite(z_m) else self.z_hold_m

    def _fault_command(self, t_s: float, z_m: float, vz_m_s: float) -> ForceCommand:
        f_ff = self.filter.value_n if self.filter.value_n is not None else 0.0
        if not (math.isfinite(z_m) and math.isfinite(vz_m_s) and math.isfinite(self.z_hold_m)):
            # nothing to feed back: hover thrust for the known mass, minus the last contact force
            u = self.mass.mass_kg * self.config.g0_m_s2 - f_ff
            out = SmcOutput(min(max(u, self.smc.thrust_min_n), self.smc.thrust_max_n), 0.0, 0)
        else:
            out = self.smc.position(self.z_hold_m, z_m, vz_m_s, f_ff, self.mass.mass_kg)
        return self._command(t_s, out, math.nan, self.z_hold_m)

    def _command(self, t_s: float, out: SmcOutput, e_f: float, z_ref: float,
                 k_est: float | None = None, phase: ForcePhase | None = None) -> ForceCommand:
        norm = self.mapping.normalise(out.thrust_n)
        self._sat = out.saturated or norm.saturated
        return ForceCommand(
            t_s=t_s, thrust_n=out.thrust_n, thrust_norm=norm.thrust, close_gripper=self.close_sent,
            phase=self.phase if phase is None else phase, contact=self.contact.in_contact, closed=self.closed, e_f_n=e_f,
            z_ref_m=z_ref, s_m_s=out.s_m_s,
            stiffness_n_m=self.stiffness.k_n_m if k_est is None else k_est, fault=self.fault)
