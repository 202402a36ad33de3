"""Horizontal position/velocity cascade PID (paper Fig. 3's xy position controller), sans-IO.

Theory of operation
-------------------
Both control modes of the paper share one low-level controller: the sliding-mode altitude law (40)
for z and a cascade PID for x, y on the *estimated* position. This class is the xy part:

  position loop   v_r = k_p_pos (p_r - p), clipped to ``v_max_m_s`` (skipped when a velocity
                  reference is given directly, e.g. the MPC's v_xy in trajectory mode)
  velocity loop   a_r = v_ff + k_p_vel (v_r - v) + k_i_vel \\int (v_r - v) dt
                  the integral carries the steady wind force (it is clamped, and frozen while the
                  output saturates, so a gust cannot wind it up)
  tilt            the world acceleration a_r is rotated into the heading frame and turned into
                  pitch = atan(a_fwd / g0), roll = -atan(a_left / hypot(a_fwd, g0)) (Z-Y-X, FLU: +pitch tilts the thrust
                  forward, +roll to the right); the total tilt is limited to ``tilt_max_rad``.

``step`` returns roll, pitch and the factor 1 / (cos roll cos pitch) by which the collective thrust
must grow so its vertical component stays what the altitude law asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from aerocommon.constants import STANDARD_GRAVITY_M_S2

__all__ = ["TiltCommand", "XyCascade", "XyCascadeConfig"]


class XyCascadeConfig(BaseModel):
    """Gains and limits of the xy cascade (stiffer than PX4's MPC_XY_*: the membrane must land within ~3 cm)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    k_p_pos: float = Field(2.5, gt=0, description="position gain [1/s], default 2.5")
    k_p_vel: float = Field(4.5, gt=0, description="velocity gain [1/s], default 4.5")
    k_i_vel: float = Field(3.0, ge=0, description="velocity integral gain [1/s^2], default 3.0 (wind)")
    i_limit_m_s2: float = Field(2.5, gt=0, description="integrator clamp per axis [m/s^2], default 2.5")
    v_max_m_s: float = Field(0.5, gt=0, description="speed the position loop may ask for [m/s], default 0.5")
    tilt_max_rad: float = Field(0.26, gt=0, lt=1.2, description="tilt limit [rad], default 0.26 (15 deg)")
    contact_accel_max_m_s2: float = Field(0.5, gt=0, description="while the membrane presses on something: the "
                                          "most the hold may push sideways (x mass: 0.9 N at 1.84 kg; a 6 x 8 cm, "
                                          "0.2 kg payload tips at ~1.5 N on its top) [m/s^2], default 0.5")
    ref_slew_m_s: float = Field(0.15, gt=0, description="force mode: a moved hold point is approached at this "
                                "speed, not jumped to (no swing through it) [m/s], default 0.15")


@dataclass(frozen=True, slots=True)
class TiltCommand:
    roll_rad: float          # FLU roll (positive: right side down)
    pitch_rad: float         # FLU pitch (positive: nose down, thrust forward)
    thrust_scale: float      # 1 / (cos roll cos pitch): keeps the vertical thrust component
    saturated: bool          # the tilt limit clipped the command
    a_cmd_m_s2: tuple[float, float]  # world-frame acceleration asked for (after the limit)


class XyCascade:
    """Sans-IO xy cascade; call ``reset`` when it takes over, then ``step`` every control tick."""

    def __init__(self, config: XyCascadeConfig | None = None, g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.config = config if config is not None else XyCascadeConfig()
        self.g0 = g0_m_s2
        self.reset()

    def reset(self, integral_m_s2: tuple[float, float] = (0.0, 0.0)) -> None:
        """Start again; ``integral_m_s2`` seeds the wind estimate (e.g. carried over between phases)."""
        self.integral = [float(integral_m_s2[0]), float(integral_m_s2[1])]
        self._t_s: float | None = None

    def step(self, t_s: float, position_m: tuple[float, float], velocity_m_s: tuple[float, float],
             yaw_rad: float, *, position_ref_m: tuple[float, float] | None = None,
             velocity_ref_m_s: tuple[float, float] = (0.0, 0.0), integrate: bool = True,
             in_contact: bool = False) -> TiltCommand:
        """One tick at vehicle time ``t_s``.

        Args:
            position_m, velocity_m_s: estimated xy position [m] and velocity [m/s], world ENU.
            yaw_rad: heading (ENU, from +x CCW) the attitude will be flown at.
            position_ref_m: xy to hold; None flies ``velocity_ref_m_s`` alone.
            velocity_ref_m_s: velocity reference (position mode: a feed-forward added to the loop).
            integrate: False freezes the wind integral (a commanded move: it would learn the drag of
                the motion and swing past the stop unwinding it).
            in_contact: the membrane presses on something that holds it sideways: the integral is frozen
                (held against a drifting estimate it would wind up until it tips the payload) and the
                push is limited to ``contact_accel_max_m_s2`` on top of it.
        """
        c = self.config
        dt = 0.0 if self._t_s is None else min(max(t_s - self._t_s, 0.0), 0.1)
        self._t_s = t_s
        vr = [velocity_ref_m_s[0], velocity_ref_m_s[1]]
        if position_ref_m is not None:
            ex, ey = position_ref_m[0] - position_m[0], position_ref_m[1] - position_m[1]
            vx, vy = c.k_p_pos * ex, c.k_p_pos * ey
            n = math.hypot(vx, vy)
            if n > c.v_max_m_s:
                vx, vy = vx * c.v_max_m_s / n, vy * c.v_max_m_s / n
            vr = [vr[0] + vx, vr[1] + vy]
        ev = (vr[0] - velocity_m_s[0], vr[1] - velocity_m_s[1])
        a = [c.k_p_vel * ev[i] for i in range(2)]
        if in_contact:
            n = math.hypot(a[0], a[1])
            if n > c.contact_accel_max_m_s2:
                a = [a[0] * c.contact_accel_max_m_s2 / n, a[1] * c.contact_accel_max_m_s2 / n]
        a = [a[0] + self.integral[0], a[1] + self.integral[1]]
        a_max = self.g0 * math.tan(c.tilt_max_rad)
        n = math.hypot(a[0], a[1])
        saturated = n > a_max
        if saturated:
            a = [a[0] * a_max / n, a[1] * a_max / n]
        elif integrate and not in_contact:  # conditional integration: no wind-up while the tilt limit holds the output
            for i in range(2):
                self.integral[i] = min(max(self.integral[i] + c.k_i_vel * ev[i] * dt, -c.i_limit_m_s2),
                                       c.i_limit_m_s2)
        cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
        a_fwd = cy * a[0] + sy * a[1]
        a_left = -sy * a[0] + cy * a[1]
        pitch = math.atan2(a_fwd, self.g0)
        roll = -math.atan2(a_left, math.hypot(a_fwd, self.g0))  # exact: thrust axis along (a, g0)
        scale = 1.0 / (math.cos(roll) * math.cos(pitch))
        return TiltCommand(roll, pitch, scale, saturated, (a[0], a[1]))
