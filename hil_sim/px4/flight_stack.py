"""PX4-like multicopter flight stack, sans-IO: position -> velocity -> attitude -> rate -> mixer.

Theory of operation
-------------------
``FlightStack.update(t_s, pos, vel, q, rates)`` runs one control tick on explicit time and state (world
ENU, body FLU, quaternion wxyz) and returns per-rotor thrust commands [N] for the airframe (or ``None``
when disarmed: motors off): it is the :class:`~hil_sim.physics.simulation.Controller` the physics
steps (``hil_sim.px4.vehicle`` injects it). The autopilot hands it the commander's setpoint with
``set_setpoint`` (the types are :mod:`hil_sim.px4.setpoints`, re-exported here):

* ``TrajectorySetpoint``: PX4's ``trajectory_setpoint`` semantics per axis. A finite position is
  tracked (P, with the finite velocity as feed-forward); otherwise a finite velocity is tracked;
  an axis with neither holds zero velocity. Yaw: a finite ``yaw_rad`` is tracked, else a finite
  ``yaw_rate_rad_s`` is integrated into the yaw setpoint, else the yaw is held. Velocities are clamped
  to the MPC_*_VEL_MAX limits. The velocity PI output is an acceleration turned into a thrust vector
  with the hover thrust (as PX4's ``PositionControl``), with the tilt limit.
* ``AttitudeSetpoint``: quaternion + normalised collective thrust in [0, 1], as PX4 maps
  SET_ATTITUDE_TARGET: ``thrust_n = thrust_norm * max_total_thrust`` (linear; with ``thrust_curve`` set,
  the realism's thrust model, through it), so the hover thrust ``hover_thrust`` (MPC_THR_HOVER) gives
  zero vertical acceleration.
* ``IdleSetpoint``: armed, rotors at idle.

Velocity responses are close to first order (Table 1) because the velocity P gain dominates and the
inner loops are several times faster; yaw has no rate feed-forward on purpose (first-order yaw-rate
response with tau = 1 / att_p_yaw). Measured with eq. (7a), default gains, 500/250 Hz:
k_x = k_y = 1.02, tau_x = tau_y = 0.50 s; k_z = 1.01, tau_z = 0.40 s; k_yaw = 1.00, tau_yaw = 0.53 s
(Table 1: 0.51, 0.51, 0.40, 0.54 s; gains 1.0). The land detector (PX4 LNDMC-like) has three stages:
ground contact (descent commanded but no vertical motion, thrust below hover), maybe landed (thrust
below ``land_low_thrust_fraction`` x hover), landed; each must hold ``land_trigger_time_s``.
While landed and not commanded upwards, thrust is held at the minimum and integrators are reset.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from aerocommon.types import Vec3
from hil_sim.config.sim import FlightStackParams, VehicleParams
from hil_sim.physics.airframe import Mixer
from hil_sim.px4.setpoints import AttitudeSetpoint, IdleSetpoint, Setpoint, TrajectorySetpoint  # re-exported

__all__ = ["LIMIT_PARAMS", "AttitudeSetpoint", "FlightStack", "IdleSetpoint", "Setpoint", "StateFilter",
           "TrajectorySetpoint"]


def _rot_to_quat(m: tuple[float, ...]) -> tuple[float, float, float, float]:
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = m
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    return q


Quat = tuple[float, float, float, float]
# (t, pos, vel, q, rates) true -> (pos, vel, q, rates) as the estimator has them.
StateFilter = Callable[[float, Vec3, Vec3, Quat, Vec3], tuple[Vec3, Vec3, Quat, Vec3]]

# PX4 parameter -> FlightStackParams field (MPC_TILTMAX_AIR is in degrees on the wire).
LIMIT_PARAMS = {"MPC_XY_VEL_MAX": "max_vel_xy_m_s", "MPC_Z_VEL_MAX_UP": "max_vel_up_m_s",
                "MPC_Z_VEL_MAX_DN": "max_vel_down_m_s", "MPC_TILTMAX_AIR": "tilt_max_rad",
                "MPC_THR_MAX": "thrust_max", "MPC_THR_MIN": "thrust_min"}


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class FlightStack:
    """The cascade controller, mixer and land detector (see module docstring)."""

    def __init__(self, vehicle: VehicleParams, params: FlightStackParams, gravity_m_s2: float) -> None:
        self.vehicle = vehicle
        self.params = params
        self.g = gravity_m_s2
        self.mixer = Mixer(vehicle)
        self.max_total_thrust_n = vehicle.max_total_thrust_n
        true_hover = vehicle.mass_kg * gravity_m_s2 / self.max_total_thrust_n
        self.hover_thrust: float = params.hover_thrust if params.hover_thrust is not None else true_hover
        # Delivered thrust fraction for a normalised thrust (None: linear). hil_sim.px4.realism_layer sets PX4's
        # THR_MDL_FAC inverse over the rotor's true curve here.
        self.thrust_curve: Callable[[float], float] | None = None
        # What EKF2 makes of the true state (None: fly on truth, the ideal preset). hil_sim.px4.realism_layer
        # installs the estimator here so the cascade and the land detector fly on the estimate, as on PX4.
        self.state_filter: StateFilter | None = None
        self.thr_mdl_fac = 0.0  # THR_MDL_FAC, read by the realism's thrust curve
        self.armed = False
        self.setpoint: Setpoint = IdleSetpoint()
        self.landed = True
        self.maybe_landed = True
        self.ground_contact = True
        # Outputs of the last tick, for telemetry (ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED).
        self.thrust_norm = 0.0
        self.attitude_sp_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
        self.velocity_sp_m_s: Vec3 = (0.0, 0.0, 0.0)
        self.rate_sp_rad_s: Vec3 = (0.0, 0.0, 0.0)
        self._yaw_sp = vehicle.start_yaw_rad
        self._t_last: float | None = None
        self._vel_i = [0.0, 0.0, 0.0]
        self._rate_i = [0.0, 0.0, 0.0]
        self._stage_since: list[float | None] = [None, None, None]
        self._gc_thrust: float | None = None
        self._kp_pos = (params.pos_p_xy, params.pos_p_xy, params.pos_p_z)
        self._k_vel = ((params.vel_p_xy, params.vel_i_xy),) * 2 + ((params.vel_p_z, params.vel_i_z),)
        self._tan_tilt = math.tan(params.tilt_max_rad)
        self._inertia = vehicle.inertia_kg_m2

    # -- commander interface ------------------------------------------------------------------
    def arm(self) -> None:
        """Arm: rotors go to idle until a setpoint arrives."""
        if not self.armed:
            self.armed = True
            self.setpoint = IdleSetpoint()
            self._reset_integrators()

    def disarm(self) -> None:
        """Disarm: rotors stop."""
        self.armed = False
        self.setpoint = IdleSetpoint()
        self._reset_integrators()

    def set_setpoint(self, setpoint: Setpoint) -> None:
        """Replace the active setpoint (takes effect at the next tick)."""
        self.setpoint = setpoint  # a yaw-rate setpoint integrates from the present yaw setpoint

    def reset_yaw_setpoint(self, yaw_rad: float) -> None:
        """Set the latched yaw setpoint (used when a mode starts holding the current heading)."""
        self._yaw_sp = yaw_rad

    def limit_values(self) -> dict[str, float]:
        """The present values of :data:`LIMIT_PARAMS` in PX4's units."""
        out = {name: float(getattr(self.params, field)) for name, field in LIMIT_PARAMS.items()}
        out["MPC_TILTMAX_AIR"] = math.degrees(out["MPC_TILTMAX_AIR"])
        return out

    def set_param(self, name: str, value: float) -> None:
        """Obey a PX4 parameter (a limit of :data:`LIMIT_PARAMS`, THR_MDL_FAC or MPC_THR_HOVER) from now on."""
        if name == "MPC_THR_HOVER":
            self.hover_thrust = value
        elif name == "THR_MDL_FAC":
            self.thr_mdl_fac = value
        elif name in LIMIT_PARAMS:
            v = math.radians(value) if name == "MPC_TILTMAX_AIR" else value
            self.params = self.params.model_copy(update={LIMIT_PARAMS[name]: v})
            self._tan_tilt = math.tan(self.params.tilt_max_rad)

    def _reset_integrators(self) -> None:
        self._vel_i = [0.0, 0.0, 0.0]
        self._rate_i = [0.0, 0.0, 0.0]

    # -- control tick -------------------------------------------------------------------------
    def update(
        self,
        t_s: float,
        pos_m: Vec3,
        vel_m_s: Vec3,
        q_wxyz: tuple[float, float, float, float],
        rates_flu_rad_s: Vec3,
    ) -> list[float] | None:
        """One control tick; returns per-rotor thrust commands [N], or None when disarmed."""
        dt = 0.0 if self._t_last is None else max(0.0, t_s - self._t_last)
        self._t_last = t_s
        if self.state_filter is not None:
            pos_m, vel_m_s, q_wxyz, rates_flu_rad_s = self.state_filter(t_s, pos_m, vel_m_s, q_wxyz, rates_flu_rad_s)
        qw, qx, qy, qz = q_wxyz
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if not self.armed:
            self._yaw_sp = yaw
            self.thrust_norm = 0.0
            self._update_land_detector(t_s, vel_m_s, 0.0, descending=True)
            return None
        sp = self.setpoint
        if isinstance(sp, IdleSetpoint):
            self._yaw_sp = yaw
            self._reset_integrators()
            self.thrust_norm = self.mixer.idle_rotor_thrust_n * 6 / self.max_total_thrust_n
            self._update_land_detector(t_s, vel_m_s, self.thrust_norm, descending=True)
            return [self.mixer.idle_rotor_thrust_n] * self.vehicle.rotor_count
        if isinstance(sp, AttitudeSetpoint):
            q_sp = sp.q_wxyz
            thrust_norm = sp.thrust_norm
            ff = sp.body_rates_ff_rad_s
            self._yaw_sp = yaw
            self._vel_i = [0.0, 0.0, 0.0]
            climbing = thrust_norm > self.params.land_low_thrust_fraction * self.hover_thrust
            descending = not climbing
        else:
            q_sp, thrust_norm, climbing, descending = self._position_velocity(dt, sp, pos_m, vel_m_s, yaw)
            ff = (0.0, 0.0, 0.0)
        if self.landed and not climbing:
            thrust_norm = self.params.thrust_min
            self._reset_integrators()
            self._yaw_sp = yaw
        self.thrust_norm = thrust_norm
        self.attitude_sp_wxyz = q_sp
        self._update_land_detector(t_s, vel_m_s, thrust_norm, descending)
        torque = self._attitude_rate(dt, q_wxyz, q_sp, rates_flu_rad_s, ff, low=self.landed)
        delivered = thrust_norm if self.thrust_curve is None else self.thrust_curve(thrust_norm)
        return self.mixer.mix(delivered * self.max_total_thrust_n, torque)

    def _position_velocity(
        self, dt: float, sp: TrajectorySetpoint, pos: Vec3, vel: Vec3, yaw: float
    ) -> tuple[tuple[float, float, float, float], float, bool, bool]:
        """Position P and velocity PI -> (attitude setpoint, normalised thrust, climbing, descending)."""
        v_sp = self._velocity_setpoint(sp, pos)
        # Yaw setpoint.
        if not math.isnan(sp.yaw_rad):
            self._yaw_sp = sp.yaw_rad
        elif not math.isnan(sp.yaw_rate_rad_s):
            self._yaw_sp = _wrap(self._yaw_sp + sp.yaw_rate_rad_s * dt)
        tx, ty, tz, mag, thrust_norm = self._thrust_vector(dt, v_sp, vel)
        q_sp = self._attitude_from_thrust(tx / mag, ty / mag, tz / mag)
        climbing = v_sp[2] > 0.1 or (not math.isnan(sp.position_m[2]) and sp.position_m[2] > pos[2] + 0.1)
        # "Hit ground": a descent is commanded but the vehicle moves at less than half of it (a vehicle
        # that merely starts descending follows within ~tau, so this does not fire in the air).
        descending = v_sp[2] < -0.05 and abs(vel[2]) < 0.5 * abs(v_sp[2])
        return q_sp, thrust_norm, climbing, descending

    def _velocity_setpoint(self, sp: TrajectorySetpoint, pos: Vec3) -> list[float]:
        """Per axis: P on a finite position plus the finite velocity as feed-forward, within the limits."""
        p = self.params
        v_sp = [0.0, 0.0, 0.0]
        kp_pos = self._kp_pos
        for i, (ps, vs) in enumerate(zip(sp.position_m, sp.velocity_m_s, strict=True)):
            ff = 0.0 if vs != vs else vs  # NaN test without a call
            v_sp[i] = ff if ps != ps else kp_pos[i] * (ps - pos[i]) + ff
        # Limits (PX4 MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP/DN).
        vh = math.hypot(v_sp[0], v_sp[1])
        if vh > p.max_vel_xy_m_s:
            s = p.max_vel_xy_m_s / vh
            v_sp[0] *= s
            v_sp[1] *= s
        v_sp[2] = min(p.max_vel_up_m_s, max(-p.max_vel_down_m_s, v_sp[2]))
        self.velocity_sp_m_s = (v_sp[0], v_sp[1], v_sp[2])
        return v_sp

    def _thrust_vector(
        self, dt: float, v_sp: list[float], vel: Vec3
    ) -> tuple[float, float, float, float, float]:
        """Velocity PI -> normalised thrust vector (tx, ty, tz), its norm and the thrust to command."""
        p = self.params
        # Velocity PI -> acceleration (PX4 PositionControl::_velocityControl).
        acc = [0.0, 0.0, 0.0]
        lim = p.vel_i_limit_m_s2
        frozen = self.landed
        vi = self._vel_i
        for i, (kp, ki) in enumerate(self._k_vel):
            e = v_sp[i] - vel[i]
            if not frozen:
                vi[i] = min(lim, max(-lim, vi[i] + ki * e * dt))
            acc[i] = kp * e + vi[i]
        # Thrust vector in normalised units: hover thrust balances gravity.
        scale = self.hover_thrust / self.g
        tx, ty, tz = acc[0] * scale, acc[1] * scale, (acc[2] + self.g) * scale
        tz = max(tz, p.thrust_min)
        # Tilt limit: shrink the horizontal part.
        th = math.hypot(tx, ty)
        th_max = tz * self._tan_tilt
        if th > th_max:
            tx *= th_max / th
            ty *= th_max / th
            th = th_max
        mag = math.sqrt(tx * tx + ty * ty + tz * tz)
        if mag > p.thrust_max:
            # Keep the vertical component first (PX4 prioritises altitude).
            tz = min(tz, p.thrust_max)
            room = math.sqrt(max(0.0, p.thrust_max**2 - tz * tz))
            if th > room and th > 0.0:
                tx *= room / th
                ty *= room / th
            mag = math.sqrt(tx * tx + ty * ty + tz * tz)
        thrust_norm = min(p.thrust_max, max(p.thrust_min, mag))
        if self.ground_contact and v_sp[2] < 0.0:
            # PX4 ramps the thrust down on ground contact so the land detector sees low throttle.
            if self._gc_thrust is None:
                self._gc_thrust = thrust_norm
            self._gc_thrust = max(p.thrust_min, self._gc_thrust - self.hover_thrust * dt)
            thrust_norm = min(thrust_norm, self._gc_thrust)
        else:
            self._gc_thrust = None
        return tx, ty, tz, mag, thrust_norm

    def _attitude_from_thrust(self, zx: float, zy: float, zz: float) -> tuple[float, float, float, float]:
        """The attitude whose body z is the unit thrust direction and whose heading is the yaw setpoint."""
        cx, cy = math.cos(self._yaw_sp), math.sin(self._yaw_sp)
        yx, yy, yz = zy * 0.0 - zz * cy, zz * cx - zx * 0.0, zx * cy - zy * cx  # z x (cx, cy, 0)
        n = math.sqrt(yx * yx + yy * yy + yz * yz)
        yx, yy, yz = yx / n, yy / n, yz / n
        xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
        return _rot_to_quat((xx, yx, zx, xy, yy, zy, xz, yz, zz))

    def _attitude_rate(
        self,
        dt: float,
        q: tuple[float, float, float, float],
        q_sp: tuple[float, float, float, float],
        w: Vec3,
        ff: Vec3,
        low: bool,
    ) -> Vec3:
        p = self.params
        # Body-frame error quaternion q_e = q^-1 * q_sp (PX4 AttitudeControl, without yaw weighting).
        aw, ax, ay, az = q[0], -q[1], -q[2], -q[3]
        bw, bx, by, bz = q_sp
        ew = aw * bw - ax * bx - ay * by - az * bz
        ex = aw * bx + ax * bw + ay * bz - az * by
        ey = aw * by - ax * bz + ay * bw + az * bx
        ez = aw * bz + ax * by - ay * bx + az * bw
        if ew < 0.0:
            ex, ey, ez = -ex, -ey, -ez
        k = (p.att_p_rp, p.att_p_rp, p.att_p_yaw)
        rmax = p.max_rate_rad_s
        rate_sp = [
            min(rmax[i], max(-rmax[i], 2.0 * k[i] * e + ff[i])) for i, e in enumerate((ex, ey, ez))
        ]
        self.rate_sp_rad_s = (rate_sp[0], rate_sp[1], rate_sp[2])
        # Rate PI in physical units: torque = J (P e + I) + w x J w.
        jx, jy, jz = self._inertia
        torque = [0.0, 0.0, 0.0]
        for i, j in enumerate((jx, jy, jz)):
            e = rate_sp[i] - w[i]
            if not low:
                self._rate_i[i] = min(3.0, max(-3.0, self._rate_i[i] + p.rate_i[i] * e * dt))
            torque[i] = j * (p.rate_p[i] * e + self._rate_i[i])
        wx, wy, wz = w
        torque[0] += (jz - jy) * wy * wz
        torque[1] += (jx - jz) * wz * wx
        torque[2] += (jy - jx) * wx * wy
        return (torque[0], torque[1], torque[2])

    def _update_land_detector(self, t_s: float, vel: Vec3, thrust_norm: float, descending: bool) -> None:
        p = self.params
        still = abs(vel[2]) < p.land_vz_max_m_s and math.hypot(vel[0], vel[1]) < 0.5
        conds = [
            still and descending and thrust_norm < self.hover_thrust,
            still and thrust_norm <= p.land_low_thrust_fraction * self.hover_thrust + 1e-9,
            still and thrust_norm <= p.land_low_thrust_fraction * self.hover_thrust + 1e-9,
        ]
        stages = [False, False, False]
        for i, c in enumerate(conds):
            if c and (i == 0 or stages[i - 1]):
                if self._stage_since[i] is None:
                    self._stage_since[i] = t_s
                stages[i] = t_s - self._stage_since[i] >= p.land_trigger_time_s  # type: ignore[operator]
            else:
                self._stage_since[i] = None
        if not self.armed:
            stages = [True, True, True] if still else stages
        was_landed = self.landed
        self.ground_contact, self.maybe_landed, landed = stages
        # Leaving 'landed' happens at once when thrust rises above the low-thrust level.
        if was_landed and not landed and thrust_norm <= p.land_low_thrust_fraction * self.hover_thrust + 1e-9:
            landed = True
        self.landed = landed
