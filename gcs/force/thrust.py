"""Thrust mapping u_T [N] -> the autopilot's normalised thrust, and the payload-mass feed-forward state."""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.force.config import ThrustMapConfig
from gcs.force.thrust_model import ThrustCurve

__all__ = ["MassFeedForward", "NormalisedThrust", "ThrustMapping"]


@dataclass(frozen=True, slots=True)
class NormalisedThrust:
    thrust: float        # command for SET_ATTITUDE_TARGET.thrust, in [min_thrust, max_thrust]
    saturated: int       # +1 clipped at max, -1 at min, 0 not clipped


class ThrustMapping:
    """Map u_T [N] <-> normalised thrust for a level vehicle over the thrust curve (`ThrustCurve`).

    F_max: max_thrust_n if configured, else m_empty g0 / curve(hover_thrust). It describes the
    propulsion, so it does not change with the payload (the payload enters u_T). With PX4's
    THR_MDL_FAC right (the default) the map is linear: `newton_per_unit` N per unit command.
    """

    def __init__(self, config: ThrustMapConfig | None = None, g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.config = config if config is not None else ThrustMapConfig()
        c = self.config
        self.curve = ThrustCurve(c.thr_mdl_fac, c.rotor_curve_factor)
        self.newton_per_unit = (c.max_thrust_n if c.max_thrust_n is not None
                                else c.empty_mass_kg * g0_m_s2 / self.curve.fraction(c.hover_thrust))

    @property
    def thrust_min_n(self) -> float:
        return self.to_newton(self.config.min_thrust)

    @property
    def thrust_max_n(self) -> float:
        return self.to_newton(self.config.max_thrust)

    def normalise(self, thrust_n: float) -> NormalisedThrust:
        if not math.isfinite(thrust_n):
            msg = f"ThrustMapping.normalise: thrust_n must be finite (got {thrust_n!r})"
            raise ValueError(msg)
        u = self.curve.setpoint(thrust_n / self.newton_per_unit) if thrust_n > 0.0 else 0.0
        if u > self.config.max_thrust:
            return NormalisedThrust(self.config.max_thrust, +1)
        if u < self.config.min_thrust:
            return NormalisedThrust(self.config.min_thrust, -1)
        return NormalisedThrust(u, 0)

    def reanchor(self, thrust: float, weight_n: float) -> None:
        """A hover measured in flight: `thrust` (normalised) held `weight_n` (what the feed-forward will ask
        for it), so F_max = weight / curve(thrust); the saved hover-thrust parameter is no longer used."""
        frac = self.curve.fraction(thrust)
        if not (math.isfinite(weight_n) and weight_n > 0.0 and frac > 1e-3):
            msg = f"ThrustMapping.reanchor: need weight > 0 and a thrust that lifts (got {weight_n!r}, {thrust!r})"
            raise ValueError(msg)
        self.newton_per_unit = weight_n / frac

    def to_newton(self, thrust: float) -> float:
        return self.curve.fraction(thrust) * self.newton_per_unit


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
