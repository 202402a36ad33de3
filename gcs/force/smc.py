"""Sliding-mode altitude tracker, eqs. (35)-(40), re-derived for ENU (z up).

Derivation (docs/deviations.md has the long form). Vertical dynamics in ENU, level
vehicle, contact force f (compression positive, pushes the vehicle up):

    m z'' = u_T + f - m g0                                   (32a in ENU)

With e = z_r - z and the surface s = de/dt + c e (c > 0; the printed s = de/dt - c e is unstable),
imposing ds/dt = -eta sat(s / epsilon) and dropping d2z_r/dt2 gives

    u_T = m (g0 + c de/dt + eta sat(s / epsilon)) - f         (40 in ENU)

which is the printed (40) once z is flipped (e_down = -e_up, s_down = -s_up). de/dt is read as
-dz/dt (the reference treated as quasi-static; ``vz_ref_m_s`` adds a known reference rate): the
literal reading makes dz_r/dt = -k_p df/dt part of the damping, which multiplies it by the contact
stiffness and destabilises the jammed contact. Inside the boundary layer the loop is
z'' + (c + eta/epsilon) z' + (c eta/epsilon) z = (c eta/epsilon) z_r: poles -3 and -5 for Table 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["SlidingModeAltitude", "SmcOutput", "sat", "sign"]


def sat(y: float) -> float:
    """Saturation function of (38): y clipped to [-1, 1]."""
    return -1.0 if y < -1.0 else (min(y, 1.0))


def sign(y: float) -> float:
    """Signum of (36)/(37) (0 at 0)."""
    return (y > 0.0) - (y < 0.0)


@dataclass(frozen=True, slots=True)
class SmcOutput:
    thrust_n: float          # cumulative thrust u_T after clamping [N]
    s_m_s: float             # sliding variable s [m/s]
    saturated: int           # +1 clamped at max thrust, -1 at min, 0 not clamped


class SlidingModeAltitude:
    """Stateless law (40): call ``position`` (altitude tracking) or ``velocity`` (approach)."""

    def __init__(self, c: float, eta: float, epsilon: float, switching: Literal["sat", "sign"],
                 g0_m_s2: float, thrust_min_n: float, thrust_max_n: float) -> None:
        if switching not in ("sat", "sign"):
            msg = f"SlidingModeAltitude: switching must be 'sat' or 'sign' (got {switching!r})"
            raise ValueError(msg)
        self.c, self.eta, self.epsilon = c, eta, epsilon
        self.switching = switching
        self.g0 = g0_m_s2
        self.thrust_min_n, self.thrust_max_n = thrust_min_n, thrust_max_n

    def _reach(self, s: float) -> float:
        return sat(s / self.epsilon) if self.switching == "sat" else sign(s)

    def clamp(self, u: float, s: float) -> SmcOutput:
        """`u` clamped to the thrust limits (for a law computed outside this class)."""
        return self._clamp(u, s)

    def _clamp(self, u: float, s: float) -> SmcOutput:
        if u > self.thrust_max_n:
            return SmcOutput(self.thrust_max_n, s, +1)
        if u < self.thrust_min_n:
            return SmcOutput(self.thrust_min_n, s, -1)
        return SmcOutput(u, s, 0)

    def position(self, z_ref_m: float, z_m: float, vz_m_s: float, f_m_n: float, mass_kg: float,
                 vz_ref_m_s: float = 0.0) -> SmcOutput:
        """u_T [N] tracking altitude ``z_ref_m`` (ENU, m) with measured contact force ``f_m_n``."""
        e = z_ref_m - z_m
        de = vz_ref_m_s - vz_m_s
        s = de + self.c * e                                        # (35a), stable sign
        u = mass_kg * (self.g0 + self.c * de + self.eta * self._reach(s)) - f_m_n   # (40)
        return self._clamp(u, s)

    def velocity(self, vz_ref_m_s: float, vz_m_s: float, f_m_n: float, mass_kg: float) -> SmcOutput:
        """u_T [N] holding vertical speed ``vz_ref_m_s`` (the surface s = de/dt, i.e. c = 0)."""
        s = vz_ref_m_s - vz_m_s
        u = mass_kg * (self.g0 + self.eta * self._reach(s)) - f_m_n
        return self._clamp(u, s)
