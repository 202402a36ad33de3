"""The setpoints PX4's flight stack tracks, world ENU / body FLU: trajectory, attitude + thrust, idle.

Shared by the offboard decoding (``hil_sim.px4.setpoint_decoding``), the commander and navigator (the
autopilot's own modes), the pilot's sticks (``hil_sim.px4.failsafe``) and the flight stack that tracks
them (``hil_sim.px4.flight_stack``, which re-exports them). NaN means "not set", as in PX4's
``trajectory_setpoint``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.types import Vec3

__all__ = ["AttitudeSetpoint", "IdleSetpoint", "Setpoint", "TrajectorySetpoint"]

_NAN = float("nan")


def _finite3(v: Vec3, what: str) -> None:
    if len(v) != 3 or any(math.isinf(c) for c in v):
        msg = f"{what}: must be 3 finite-or-NaN numbers (got {v})"
        raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class TrajectorySetpoint:
    """Position / velocity / yaw setpoint, world ENU. NaN means 'not set' (PX4 trajectory_setpoint)."""

    position_m: Vec3 = (_NAN, _NAN, _NAN)
    velocity_m_s: Vec3 = (_NAN, _NAN, _NAN)
    yaw_rad: float = _NAN
    yaw_rate_rad_s: float = _NAN

    def __post_init__(self) -> None:
        _finite3(self.position_m, "TrajectorySetpoint.position_m")
        _finite3(self.velocity_m_s, "TrajectorySetpoint.velocity_m_s")
        if math.isinf(self.yaw_rad) or math.isinf(self.yaw_rate_rad_s):
            msg = f"TrajectorySetpoint: yaw must be finite or NaN (got {self.yaw_rad}, {self.yaw_rate_rad_s})"
            raise ValueError(msg)

    @classmethod
    def position(cls, position_m: Vec3, yaw_rad: float = _NAN) -> TrajectorySetpoint:
        """Hold a position [m] (ENU) and optionally a yaw [rad]."""
        pos = (float(position_m[0]), float(position_m[1]), float(position_m[2]))
        return cls(position_m=pos, yaw_rad=yaw_rad)

    @classmethod
    def velocity(
        cls, velocity_m_s: Vec3, yaw_rad: float = _NAN, yaw_rate_rad_s: float = _NAN
    ) -> TrajectorySetpoint:
        """Track an ENU velocity [m/s] with a yaw [rad] or a yaw rate [rad/s] (CCW positive)."""
        v = (float(velocity_m_s[0]), float(velocity_m_s[1]), float(velocity_m_s[2]))
        return cls(velocity_m_s=v, yaw_rad=yaw_rad, yaw_rate_rad_s=yaw_rate_rad_s)


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    """Attitude (quaternion wxyz, world ENU <- body FLU) + normalised collective thrust in [0, 1]."""

    q_wxyz: tuple[float, float, float, float]
    thrust_norm: float
    body_rates_ff_rad_s: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (0.0 <= self.thrust_norm <= 1.0):
            msg = f"AttitudeSetpoint.thrust_norm must be in [0, 1] (got {self.thrust_norm})"
            raise ValueError(msg)
        n = math.sqrt(sum(c * c for c in self.q_wxyz)) if len(self.q_wxyz) == 4 else 0.0
        if not (math.isfinite(n) and abs(n - 1.0) < 0.1):
            msg = f"AttitudeSetpoint.q_wxyz must be a unit quaternion (got {self.q_wxyz})"
            raise ValueError(msg)
        if any(not math.isfinite(c) for c in self.body_rates_ff_rad_s):
            msg = f"AttitudeSetpoint.body_rates_ff_rad_s must be finite (got {self.body_rates_ff_rad_s})"
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class IdleSetpoint:
    """Armed with the rotors at idle (PX4 after arming, before a setpoint)."""


Setpoint = TrajectorySetpoint | AttitudeSetpoint | IdleSetpoint
