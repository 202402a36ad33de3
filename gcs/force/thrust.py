"""Thrust mapping u_T [N] -> the autopilot's normalised thrust, and the payload-mass feed-forward state."""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.force.config import ThrustMapConfig

__all__ = ["MassFeedForward", "NormalisedThrust", "ThrustMapping"]


@dataclass(frozen=True, slots=True)
class NormalisedThrust:
    thrust: float        # command for SET_ATTITUDE_TARGET.thrust, in [min_thrust, max_thrust]
    saturated: int       # +1 clipped at max, -1 at min, 0 not clipped


class ThrustMapping:
    """Linear map u_T [N] <-> normalised thrust for a level vehicle (hover-thrust model).

    The hover thrust is the autopilot's `ParamKey.HOVER_THRUST` (PX4: MPC_THR_HOVER), read at preflight.

    Newtons per unit command: max_thrust_n if configured, else m_empty g0 / hover_thrust. The scale
    describes the propulsion, so it does not change with the payload (the payload enters u_T).
    """

    def __init__(self, config: ThrustMapConfig | None = None, g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.config = config if config is not None else ThrustMapConfig()
        c = self.config
        self.newton_per_unit = (c.max_thrust_n if c.max_thrust_n is not None
                                else c.empty_mass_kg * g0_m_s2 / c.hover_thrust)

    @property
    def thrust_min_n(self) -> float:
        return self.config.min_thrust * self.newton_per_unit

    @property
    def thrust_max_n(self) -> float:
        return self.config.max_thrust * self.newton_per_unit

    def normalise(self, thrust_n: float) -> NormalisedThrust:
        if not math.isfinite(thrust_n):
            msg = f"ThrustMapping.normalise: thrust_n must be finite (got {thrust_n!r})"
            raise ValueError(msg)
        u = thrust_n / self.newton_per_unit
        if u > self.config.max_thrust:
            return NormalisedThrust(self.config.max_thrust, +1)
        if u < self.config.min_thrust:
            return NormalisedThrust(self.config.min_thrust, -1)
        return NormalisedThrust(u, 0)

    def to_newton(self, thrust: float) -> float:
        return thrust * self.newton_per_unit


class MassFeedForward:
    """Vehicle mass used by the SMC: empty mass plus the payload mass measured after lift."""

    def __init__(self, empty_mass_kg: float) -> None:
        self.empty_mass_kg = empty_mass_kg
        self.payload_mass_kg = 0.0

    @property
    def mass_kg(self) -> float:
        return self.empty_mass_kg + self.payload_mass_kg

    def set_payload(self, payload_mass_kg: float) -> None:
        if not (math.isfinite(payload_mass_kg) and payload_mass_kg >= 0.0):
            msg = f"MassFeedForward: payload_mass_kg must be finite and >= 0 (got {payload_mass_kg!r})"
            raise ValueError(msg)
        self.payload_mass_kg = payload_mass_kg

    def clear(self) -> None:
        """After release: back to the empty mass."""
        self.payload_mass_kg = 0.0
