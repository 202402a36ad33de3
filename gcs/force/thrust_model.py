"""The vehicle's thrust curve, measured in flight: PX4's thrust model and a two-hover-point fit (sans-IO).

PX4's mixer turns the normalised collective thrust T of SET_ATTITUDE_TARGET into a motor command u
by inverting its thrust model ``f u^2 + (1-f) u = T`` (f = THR_MDL_FAC); the rotors deliver
``F = F_max ((1-k) u + k u^2)`` with k the rotors' true curve. A tuned vehicle has k = f (T is then
linear in newtons); an untuned one (PX4's default f = 0) is convex in T, and a secant through the
hover point (m g / T_hover) underestimates the maximum. `ThrustCurve` is that chain.

`HoverAverager` averages the thrust the vehicle needed in a hover (ATTITUDE_TARGET.thrust, or the GCS's
own command in force mode), only while the vehicle is still. `fit_two_hovers` takes the empty hover and
the loaded hover (payload mass from the load cell) and solves ``m g = F_max g(T_e)``,
``(m + p) g = F_max g(T_l)`` for the vehicle's real mass m and F_max; the bounds come from the
corners of the inputs' uncertainty (hover-thrust spread, load-cell mass, the curve factor's range
when the rotors' curve is not known), and the capacity check takes the lowest.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2

__all__ = ["HoverAverager", "HoverPoint", "ThrustCurve", "ThrustFit", "fit_two_hovers"]


@dataclass(frozen=True, slots=True)
class ThrustCurve:
    """Delivered thrust / F_max as a function of the normalised setpoint T in [0, 1].

    Args:
        thr_mdl_fac: PX4's THR_MDL_FAC, read from the vehicle (the mixer inverts it).
        rotor_curve_factor: the rotors' true curve k (thrust stand); None: k = THR_MDL_FAC (tuned).
    """

    thr_mdl_fac: float = 0.0
    rotor_curve_factor: float | None = None

    def __post_init__(self) -> None:
        for name, v in (("thr_mdl_fac", self.thr_mdl_fac), ("rotor_curve_factor", self.rotor_curve_factor)):
            if v is not None and not (math.isfinite(v) and 0.0 <= v <= 1.0):
                msg = f"ThrustCurve: {name} must be in [0, 1] (got {v!r})"
                raise ValueError(msg)

    @property
    def k(self) -> float:
        return self.thr_mdl_fac if self.rotor_curve_factor is None else self.rotor_curve_factor

    def motor_command(self, thrust: float) -> float:
        """PX4's inverse of its thrust model: u with f u^2 + (1-f) u = T."""
        t = min(1.0, max(0.0, thrust))
        f = self.thr_mdl_fac
        if f <= 1e-9:
            return t
        b = 1.0 - f
        return (-b + math.sqrt(b * b + 4.0 * f * t)) / (2.0 * f)

    def fraction(self, thrust: float) -> float:
        """F / F_max for the setpoint T."""
        u = self.motor_command(thrust)
        return (1.0 - self.k) * u + self.k * u * u

    def setpoint(self, fraction: float) -> float:
        """The setpoint T that delivers F / F_max = fraction (the inverse of `fraction`)."""
        x = min(1.0, max(0.0, fraction))
        k = self.k
        u = x if k <= 1e-9 else (-(1.0 - k) + math.sqrt((1.0 - k) ** 2 + 4.0 * k * x)) / (2.0 * k)
        f = self.thr_mdl_fac
        return f * u * u + (1.0 - f) * u


@dataclass(frozen=True, slots=True)
class HoverPoint:
    """The thrust setpoint a hover needed: mean, standard error of the mean, samples."""

    thrust: float
    std_err: float
    samples: int


class HoverAverager:
    """Mean thrust setpoint over the still part of a hover (|v_z| and |a| small).

    Args:
        max_speed_m_s: samples with |v_z| above this are skipped (climbing: not a hover).
        min_samples: fewer samples give no point.
    """

    def __init__(self, max_speed_m_s: float = 0.1, min_samples: int = 10, settle_s: float = 0.5) -> None:
        self.max_speed_m_s = max_speed_m_s
        self.min_samples = min_samples
        self.settle_s = settle_s
        self._n = 0
        self._sum = 0.0
        self._sq = 0.0
        self._still_since: float | None = None

    def add(self, thrust: float, vz_m_s: float, t_s: float | None = None) -> None:
        """One sample; with its time `t_s`, only once the vehicle has been still for `settle_s` (the end of a
        climb's braking is below |v_z| 0.1 m/s and below the hover's thrust: it biased the loaded point low)."""
        if not (math.isfinite(thrust) and math.isfinite(vz_m_s)) or abs(vz_m_s) > self.max_speed_m_s:
            self._still_since = None
            return
        if t_s is not None:
            if self._still_since is None:
                self._still_since = t_s
            if t_s - self._still_since < self.settle_s:
                return
        self._n += 1
        self._sum += thrust
        self._sq += thrust * thrust

    def reset(self) -> None:
        self._n, self._sum, self._sq = 0, 0.0, 0.0
        self._still_since = None

    @property
    def point(self) -> HoverPoint | None:
        if self._n < self.min_samples:
            return None
        mean = self._sum / self._n
        var = max(self._sq / self._n - mean * mean, 0.0) * self._n / (self._n - 1)
        # samples at 50-100 Hz are correlated over the hover's ~1 s oscillation: count ~10 independent ones
        n_eff = min(self._n, 10)
        return HoverPoint(mean, math.sqrt(var / n_eff), self._n)


@dataclass(frozen=True, slots=True)
class ThrustFit:
    """What the two hover points say about the vehicle (nominal, lower and upper bound)."""

    mass_kg: float
    mass_lo_kg: float
    mass_hi_kg: float
    max_thrust_n: float  # F_max at setpoint 1
    max_thrust_lo_n: float
    max_thrust_hi_n: float
    capacity_lo_kg: float  # payload carried with the margin at the highest command, lower bound
    thrust_at_cmd_max_lo_n: float  # delivered thrust at the highest command sent, lower bound

    def summary(self) -> dict[str, float]:
        return {"vehicle_mass_kg": self.mass_kg, "vehicle_mass_lo_kg": self.mass_lo_kg,
                "vehicle_mass_hi_kg": self.mass_hi_kg, "max_thrust_n": self.max_thrust_n,
                "max_thrust_lo_n": self.max_thrust_lo_n, "max_thrust_hi_n": self.max_thrust_hi_n,
                "payload_capacity_lo_kg": self.capacity_lo_kg}


def _solve(curve: ThrustCurve, t_empty: float, t_loaded: float, payload_kg: float,
           g0: float) -> tuple[float, float] | None:
    """(m, F_max) from the two hover setpoints, None when the loaded hover is not above the empty one."""
    ge, gl = curve.fraction(t_empty), curve.fraction(t_loaded)
    if gl - ge <= 1e-6 or payload_kg <= 0.0:
        return None
    f_max = payload_kg * g0 / (gl - ge)
    return ge * f_max / g0, f_max


def fit_two_hovers(curve: ThrustCurve, empty: HoverPoint, loaded: HoverPoint, payload_kg: float,
                   payload_std_kg: float, *, margin: float, cmd_max: float, k_range: tuple[float, float] | None = None,
                   g0_m_s2: float = STANDARD_GRAVITY_M_S2) -> ThrustFit | None:
    """Fit mass and F_max; bounds over the corners of +-2 sigma and `k_range` (None: the curve's k only).

    Returns None when the loaded hover needed no more thrust than the empty one (nothing to fit).
    """
    nominal = _solve(curve, empty.thrust, loaded.thrust, payload_kg, g0_m_s2)
    if nominal is None:
        return None
    ks = (curve.k,) if k_range is None else (k_range[0], curve.k, k_range[1])
    masses, thrusts, caps, at_max = [], [], [], []
    for k, se, sl, sp in itertools.product(ks, (-2, 2), (-2, 2), (-2, 2)):
        c = ThrustCurve(curve.thr_mdl_fac, k)
        sol = _solve(c, empty.thrust + se * empty.std_err, loaded.thrust + sl * loaded.std_err,
                     max(payload_kg + sp * payload_std_kg, 1e-6), g0_m_s2)
        if sol is None:
            continue
        m, f_max = sol
        f_top = f_max * c.fraction(cmd_max)
        masses.append(m)
        thrusts.append(f_max)
        at_max.append(f_top)
        caps.append(f_top / margin / g0_m_s2 - m)
    if not masses:
        return None
    m0, f0 = nominal
    return ThrustFit(m0, min(masses), max(masses), f0, min(thrusts), max(thrusts), min(caps), min(at_max))
