"""The autopilot's realism layer (issue 12): what PX4 on a real vehicle reports and how it maps frames.

Owned by :class:`~hil_sim.px4.autopilot.Autopilot`, configured by ``sim.realism``
(``hil_sim.config.realism``); it works on the simulation it is given (flight stack, gripper, truth),
never on the autopilot. Sans-IO, driven by the autopilot tick:

* frames: the local NED origin is the boot position (PX4's estimator origin) when
  ``frames.boot_relative``; inbound local setpoints are shifted back into the world frame;
* estimate: :class:`~hil_sim.px4.realism.EstimatorModel` runs at the control rate inside the flight
  stack (its ``state_filter``): the cascade, the land detector, the commander and the telemetry all
  see the estimate, as on PX4 (truth only on ``ideal``);
* propulsion: the flight stack's thrust goes through THR_MDL_FAC (a parameter) over the true rotor
  curve; its hover thrust follows the hover-thrust estimator fed the estimate's acceleration, the
  MPC_THR_HOVER parameter stays what the parameter file says (PX4 keeps the estimate on uORB);
* gripper: the controller's own beta estimate and a load-cell-based "attached" flag.
"""

from __future__ import annotations

import math
from dataclasses import replace

from aerocommon.types import Vec3
from hil_sim.config.realism import RealismConfig
from hil_sim.px4.flight_stack import Quat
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
        self._latest: VehicleSnapshot | None = None
        if self.estimator is not None:
            fl.state_filter = self._filter
        pr = c.propulsion
        fl.thr_mdl_fac = pr.thr_mdl_fac
        k = pr.rotor_curve_factor
        # THR_MDL_FAC may be set later: the thrust curve reads the flight stack's present value.
        fl.thrust_curve = lambda t: thrust_fraction(t, fl.thr_mdl_fac, k)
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

    # ---- frames -------------------------------------------------------------------------------

    def world_setpoint(self, sp: Setpoint) -> Setpoint:
        """A local-frame setpoint (ENU axes, relative to the local origin) in the world frame."""
        o = self.local_origin_m
        if o == (0.0, 0.0, 0.0) or not isinstance(sp, TrajectorySetpoint):
            return sp
        p = sp.position_m
        return replace(sp, position_m=(p[0] + o[0], p[1] + o[1], p[2] + o[2]))

    # ---- the tick -----------------------------------------------------------------------------

    def _filter(self, t_s: float, pos: Vec3, vel: Vec3, q: Quat, rates: Vec3) -> tuple[Vec3, Vec3, Quat, Vec3]:
        """The flight stack's state: the estimator's output for this control tick."""
        assert self.estimator is not None
        w, x, y, z = q
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        truth = VehicleSnapshot(t_s, pos, vel, q, rates, yaw, tilt, bool(self.sim.flight.landed))
        self._latest = est = self.estimator.update(truth)
        return est.position_m, est.velocity_m_s, est.q_wxyz, est.rates_flu_rad_s

    def estimate(self, truth: VehicleSnapshot) -> VehicleSnapshot:
        """What EKF2 has now: the flight stack's latest estimate (the truth when there is no estimator)."""
        if self.estimator is None:
            return truth
        est = self._latest if self._latest is not None else self.estimator.update(truth)
        return replace(est, t_s=truth.t_s, landed=truth.landed)

    def tick(self, est: VehicleSnapshot, armed: bool, mpc_thr_hover: float) -> None:
        """Advance HTE (on the estimate's acceleration and vertical speed) and the gripper estimate.

        Disarmed, the estimate restarts from the MPC_THR_HOVER parameter (mc_hover_thrust_estimator's reset).
        """
        t = est.t_s
        dt = max(0.0, t - self._t_last)
        self._t_last = t
        sim = self.sim
        if self.beta_estimate is not None:
            self.beta_estimate.step(dt, bool(sim.gripper.close_commanded))
        if self.hte is None:
            return
        fl = sim.flight
        if not armed:
            self.hte.reset(mpc_thr_hover)
        acc_z = sim.truth().acceleration_m_s2[2]  # the IMU's, with the bias the estimator has not removed
        if self.estimator is not None:
            acc_z += self.estimator.acceleration_error_m_s2[2]
        self.hte.update(dt, float(fl.thrust_norm), float(acc_z), float(est.velocity_m_s[2]), armed and not est.landed)
        fl.hover_thrust = self.hte.hover_thrust

    # ---- gripper knowledge --------------------------------------------------------------------

    def gripper_wire(self, force_n: float, true_beta: float, true_attached: bool) -> tuple[float, bool]:
        """(beta, payload_attached) as the gripper itself knows them."""
        if self.beta_estimate is None:
            return true_beta, true_attached
        attached = bool(self.sim.gripper.close_commanded) and -force_n > self.cfg.gripper.attached_weight_n
        return self.beta_estimate.beta, attached
