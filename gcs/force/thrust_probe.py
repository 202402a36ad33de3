"""The carrying-capacity verdict from thrust measured in flight (sans-IO, fed by the planner's hover phases).

`ThrustProbe` collects the thrust setpoint of two hovers: the empty look hover (the GCS flies it on its
own low level, so its own command is the thrust) and the loaded weigh hover (the autopilot's velocity
loop: ATTITUDE_TARGET.thrust, what PX4 commands). After the weigh step `verdict` fits the vehicle
(`gcs.force.thrust_model.fit_two_hovers`; with an operator's `max_thrust_n` from a thrust stand,
each hover gives the mass directly) and says, with the lower bound of the fit, whether the payload
can be carried. Without a measured hover it says so and returns None: the caller falls back to the
hover-thrust parameter and says that too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gcs.force.thrust_model import HoverAverager, HoverPoint, ThrustCurve, ThrustFit, fit_two_hovers

__all__ = ["CapacityVerdict", "ThrustProbe", "rotor_curve_prior"]

# Two hovers close together cannot tell the rotors' curvature k from the vehicle's mass (at a hover
# near half thrust the fitted mass scales with (1 - k/2)), so an unknown k is a range, not THR_MDL_FAC.
# A tuned vehicle (THR_MDL_FAC > 0) has k within 0.1 of it. PX4's default 0 usually means "never tuned":
# a fixed-pitch prop's thrust goes as rpm^2 and an ESC's rpm is roughly linear in its command, sagging
# under load, so such rotors are convex; we take k in [0.2, 0.5], nominal 0.35 (our prior, not a measured
# statistic; `vehicle.rotor_curve_factor` from a thrust stand replaces it). docs/deviations.md, issue 25.
_UNTUNED_K_NOMINAL = 0.35
_UNTUNED_K_RANGE = (0.2, 0.5)
_TUNED_K_SPREAD = 0.1


def rotor_curve_prior(curve: ThrustCurve) -> tuple[ThrustCurve, tuple[float, float] | None]:
    """The curve the fit starts from and the range of k its bounds span (None: k known from a stand)."""
    if curve.rotor_curve_factor is not None:
        return curve, None
    f = curve.thr_mdl_fac
    if f <= 1e-9:
        return ThrustCurve(f, _UNTUNED_K_NOMINAL), _UNTUNED_K_RANGE
    return curve, (max(0.0, f - _TUNED_K_SPREAD), min(1.0, f + _TUNED_K_SPREAD))


@dataclass(frozen=True, slots=True)
class CapacityVerdict:
    """Whether the weighed payload can be carried, with the numbers that decided it."""

    ok: bool
    text: str  # the thrust numbers (for the abort reason or the log)
    fit: ThrustFit
    mass_warning: str | None  # the mission file's mass is off by more than 10 %


class ThrustProbe:
    """Two hover points and the verdict.

    Args:
        curve: PX4's thrust model (THR_MDL_FAC read at preflight) over the rotors' curve.
        file_mass_kg: the mission's `vehicle.mass_kg` (only compared, never used for the capacity).
        cmd_max: the highest normalised thrust the vehicle will give (min of ours and MPC_THR_MAX).
        margin: thrust margin required (mission `control.thrust_margin`).
        max_thrust_n: F_max from a thrust stand (`vehicle.max_thrust_n`), None: fitted.
    """

    def __init__(self, curve: ThrustCurve, file_mass_kg: float, cmd_max: float, margin: float,
                 max_thrust_n: float | None = None, g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.curve = curve
        self.file_mass_kg = file_mass_kg
        self.cmd_max = cmd_max
        self.margin = margin
        self.max_thrust_n = max_thrust_n
        self.g0 = g0_m_s2
        self.empty = HoverAverager()
        self.loaded = HoverAverager()
        self.fit: ThrustFit | None = None

    def verdict(self, payload_kg: float, payload_std_kg: float) -> CapacityVerdict | None:
        """After the weigh step; None when a hover point is missing (the caller says what it used instead)."""
        fit = self._fit(payload_kg, payload_std_kg)
        if fit is None:
            return None
        self.fit = fit
        ok = payload_kg <= fit.capacity_lo_kg
        src = "thrust stand" if self.max_thrust_n is not None else "fitted from the empty and loaded hover"
        text = (f"vehicle {fit.mass_kg:.3f} kg [{fit.mass_lo_kg:.3f}, {fit.mass_hi_kg:.3f}], thrust "
                f"{fit.max_thrust_n:.1f} N [{fit.max_thrust_lo_n:.1f}, {fit.max_thrust_hi_n:.1f}] at command 1 ({src}; "
                f"at least {fit.thrust_at_cmd_max_lo_n:.1f} N at {self.cmd_max:g}) / margin {self.margin:g} carries "
                f"at most {max(fit.capacity_lo_kg, 0.0):.3f} kg of payload")
        return CapacityVerdict(ok, text, fit, self.mass_warning(fit))

    def mass_warning(self, fit: ThrustFit) -> str | None:
        err = fit.mass_kg / self.file_mass_kg - 1.0
        if abs(err) <= 0.10 or fit.mass_lo_kg <= self.file_mass_kg <= fit.mass_hi_kg:
            return None  # close enough, or the fit cannot tell (a light payload or an unknown rotor curve)
        return (f"vehicle.mass_kg is {self.file_mass_kg:g} kg but the vehicle weighs {fit.mass_kg:.3f} kg in flight "
                f"({err * 100:+.0f} %, [{fit.mass_lo_kg:.3f}, {fit.mass_hi_kg:.3f}] kg)")

    def _fit(self, payload_kg: float, payload_std_kg: float) -> ThrustFit | None:
        e, ld = self.empty.point, self.loaded.point
        if self.max_thrust_n is None:
            if e is None or ld is None:
                return None
            curve, k_range = rotor_curve_prior(self.curve)
            return fit_two_hovers(curve, e, ld, payload_kg, payload_std_kg, margin=self.margin,
                                  cmd_max=self.cmd_max, k_range=k_range, g0_m_s2=self.g0)
        points = [(p, extra) for p, extra in ((e, 0.0), (ld, payload_kg)) if p is not None]
        if not points:
            return None
        return self._stand_fit(points, payload_std_kg)

    def _stand_fit(self, points: list[tuple[HoverPoint, float]], payload_std_kg: float) -> ThrustFit:
        """F_max known: each hover gives the mass; the bounds from the hover's spread and the load cell."""
        f = float(self.max_thrust_n or math.nan)
        ms = [(f * self.curve.fraction(p.thrust) / self.g0 - extra,
               f * (self.curve.fraction(p.thrust + 2 * p.std_err) - self.curve.fraction(p.thrust)) / self.g0
               + (2 * payload_std_kg if extra else 0.0)) for p, extra in points]
        m = sum(v for v, _ in ms) / len(ms)
        half = min(d for _, d in ms)
        top = f * self.curve.fraction(self.cmd_max)
        return ThrustFit(m, m - half, m + half, f, f, f, top / self.margin / self.g0 - (m + half), top)
