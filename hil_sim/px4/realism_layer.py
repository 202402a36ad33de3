"""The autopilot's realism layer (issue 12): what PX4 on a real vehicle reports and how it maps frames.

Owned by :class:`~hil_sim.px4.autopilot.Autopilot`, configured by ``sim.realism``
(``hil_sim.config.realism``); it works on the simulation it is given (flight stack, gripper, truth),
never on the autopilot. Sans-IO, driven by the autopilot tick:

* frames: the local NED origin is the boot position (PX4's estimator origin) when
  ``frames.boot_relative``; inbound local setpoints are shifted back into the world frame;
* estimate: telemetry carries :class:`~hil_sim.px4.realism.EstimatorModel`'s output, the commander and
  flight stack keep flying on truth (docs/deviations.md);
* propulsion: the flight stack's thrust goes through THR_MDL_FAC over the true rotor curve, its
  hover thrust (and MPC_THR_HOVER) follows the hover-thrust estimator;
* gripper: the controller's own beta estimate and a load-cell-based "attached" flag.
"""

from __future__ import annotations

from dataclasses import replace

from aerocommon.types import Vec3
from hil_sim.config.realism import RealismConfig
from hil_sim.px4.realism import (
    EstimatorModel,
    GripperBetaEstimate,
    HoverThrustEstimator,
    hover_thrust_for,
    thrust_fraction,
)
from hil_sim.px4.setpoints import Setpoint, TrajectorySetpoint
from hil_sim.px4.snapshot import VehicleSnapshot
from hil_sim.px4.vehicle import Px4Simulation

__all__ = ["AutopilotRealism"]


class AutopilotRealism:
    """Frames, estimate, propulsion and gripper-knowledge models for one autopilot."""

    def __init__(self, sim: Px4Simulation, boot: VehicleSnapshot, seed: int = 0) -> None:
        self.cfg: RealismConfig = sim.config.realism
        self.sim = sim
        c = self.cfg
        self.local_origin_m: Vec3 = boot.position_m if c.frames.boot_relative else (0.0, 0.0, 0.0)
        self.estimator = EstimatorModel(c.estimator, seed) if c.estimator.active else None
        fl = sim.flight
        pr = c.propulsion
        if pr.thr_mdl_fac != 0.0 or pr.rotor_curve_factor != 0.0:
            fac, k = pr.thr_mdl_fac, pr.rotor_curve_factor
            fl.thrust_curve = lambda t: thrust_fraction(t, fac, k)
        g_m_s2 = sim.config.physics.gravity_m_s2
        self.hte: HoverThrustEstimator | None = None
        if pr.hover_estimator:
            w_frac = fl.vehicle.mass_kg * g_m_s2 / fl.max_total_thrust_n
            tuned = round(hover_thrust_for(w_frac, pr.thr_mdl_fac, pr.rotor_curve_factor) / 0.05) * 0.05
            self.hte = HoverThrustEstimator(pr, g_m_s2, tuned)
            fl.hover_thrust = self.hte.hover_thrust
        g = sim.gripper
        self.beta_estimate = GripperBetaEstimate.of(c.gripper, g.params.time_constant_s, float(g.beta)) \
            if c.gripper.estimated_beta else None
        self._t_last = boot.t_s
        self._t_param = boot.t_s

    # ---- frames -------------------------------------------------------------------------------

    def world_setpoint(self, sp: Setpoint) -> Setpoint:
        """A local-frame setpoint (ENU axes, relative to the local origin) in the world frame."""
        o = self.local_origin_m
        if o == (0.0, 0.0, 0.0) or not isinstance(sp, TrajectorySetpoint):
            return sp
        p = sp.position_m
        return replace(sp, position_m=(p[0] + o[0], p[1] + o[1], p[2] + o[2]))

    # ---- the tick -----------------------------------------------------------------------------

    def estimate(self, truth: VehicleSnapshot) -> VehicleSnapshot:
        return truth if self.estimator is None else self.estimator.update(truth)

    def tick(self, truth: VehicleSnapshot, armed: bool) -> float | None:
        """Advance HTE and the gripper estimate; return a new MPC_THR_HOVER when it is due, else None."""
        t = truth.t_s
        dt = max(0.0, t - self._t_last)
        self._t_last = t
        sim = self.sim
        if self.beta_estimate is not None:
            self.beta_estimate.step(dt, bool(sim.gripper.close_commanded))
        if self.hte is None:
            return None
        fl = sim.flight
        acc = sim.truth().acceleration_m_s2
        self.hte.update(dt, float(fl.thrust_norm), float(acc[2]), float(truth.velocity_m_s[2]),
                        armed and not truth.landed)
        fl.hover_thrust = self.hte.hover_thrust
        if t - self._t_param >= self.cfg.propulsion.param_update_s:
            self._t_param = t
            return round(self.hte.hover_thrust, 4)
        return None

    # ---- gripper knowledge --------------------------------------------------------------------

    def gripper_wire(self, force_n: float, true_beta: float, true_attached: bool) -> tuple[float, bool]:
        """(beta, payload_attached) as the gripper itself knows them."""
        if self.beta_estimate is None:
            return true_beta, true_attached
        attached = bool(self.sim.gripper.close_commanded) and -force_n > self.cfg.gripper.attached_weight_n
        return self.beta_estimate.beta, attached
