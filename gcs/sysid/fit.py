"""The fit of eq. (7), sans-IO: one axis's step records in, k_i, tau_i, dead time and residual out.

The tangent (two-point) method on a normalised step response r(t) = (y - y0) / (y(inf) - y0):
tau = 3/2 (t_63% - t_28%) (7a), k = y(inf) / u(inf) (7b), dead time t_63% - tau - t_step; the residual is
the RMS of measured minus that first-order-with-dead-time model after the step. No clock, no socket:
the records come from `gcs.sysid.experiment.StepExperiment` (or any array of samples).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["AXES", "AxisFit", "IdentificationError", "StepRecord", "fit_records", "fit_step_response", "table1"]

AXES = ("x", "y", "z", "yaw")  # body-frame velocity components (FLU heading frame) and yaw rate

StepRecord = tuple[float, float, float]  # (t [s], commanded u, measured y), y in u's unit


class IdentificationError(ValueError):
    """A step response that does not allow the fit (no step, no settling, no crossing)."""


@dataclass(frozen=True, slots=True)
class AxisFit:
    """Fit of one axis: gain k [-], time constant tau [s], dead time [s], and the fit residual."""

    axis: str
    k: float
    tau_s: float
    dead_time_s: float
    u_step: float
    y_final: float
    rms_residual: float  # RMS of (measured - first-order-with-dead-time model) after the step, same unit as y
    tau_no_dead_s: float = math.nan  # (7) without a dead time: the first-order lag reaching 63 % at t_63%
    rms_no_dead: float = math.nan  # its residual
    rms_table1: float = math.nan  # residual of Table 1's k_i, tau_i (no dead time) on the same response


def _crossing(t: NDArray[np.float64], r: NDArray[np.float64], level: float) -> float:
    """First time r crosses level (r rising), linearly interpolated."""
    above = np.nonzero(r >= level)[0]
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    t0, t1, r0, r1 = t[i - 1], t[i], r[i - 1], r[i]
    return float(t0 + (level - r0) * (t1 - t0) / (r1 - r0)) if r1 != r0 else float(t1)


def fit_step_response(
    t_s: ArrayLike, u: ArrayLike, y: ArrayLike, axis: str = "x", settle_fraction: float = 0.2
) -> AxisFit:
    """Fit (7) to one step response.

    Args:
        t_s: sample times [s], increasing.
        u: commanded input at each sample (a single step from its initial value).
        y: measured output at each sample (same unit as u).
        axis: name for messages and the result.
        settle_fraction: trailing fraction of the post-step samples averaged for y(inf).

    Raises:
        IdentificationError: no step in u, too few samples, or y never crosses 28 % / 63 %.
    """
    t, uu, yy = (np.asarray(a, dtype=float).ravel() for a in (t_s, u, y))
    if not (t.shape == uu.shape == yy.shape) or t.size < 10:
        msg = f"identify {axis}: need >= 10 samples of equal length t, u, y (got {t.size}, {uu.size}, {yy.size})"
        raise IdentificationError(msg)
    du = uu - uu[0]
    amp = du[np.argmax(np.abs(du))]
    if abs(amp) < 1e-9:
        msg = f"identify {axis}: the input has no step (max |u - u0| = {abs(amp):.3g})"
        raise IdentificationError(msg)
    i_step = int(np.nonzero(np.abs(du) >= 0.5 * abs(amp))[0][0])
    t_step = float(t[i_step])
    y0 = float(np.mean(yy[: max(1, i_step)]))
    post = slice(i_step, None)
    n_post = t.size - i_step
    n_tail = max(3, round(settle_fraction * n_post))
    if n_post < n_tail + 5:
        msg = f"identify {axis}: only {n_post} samples after the step at t = {t_step:.3f} s"
        raise IdentificationError(msg)
    u_inf = float(np.mean(uu[-n_tail:]) - uu[0])
    y_inf = float(np.mean(yy[-n_tail:]) - y0)
    if abs(y_inf) < 1e-6 * max(1.0, abs(u_inf)):
        msg = f"identify {axis}: the output did not move (y(inf) - y0 = {y_inf:.3g})"
        raise IdentificationError(msg)
    r = (yy[post] - y0) / y_inf
    tp = t[post]
    t28, t63 = _crossing(tp, r, 0.28), _crossing(tp, r, 0.63)
    if math.isnan(t28) or math.isnan(t63):
        msg = f"identify {axis}: the normalised response never reached 28 % / 63 % (max {float(np.max(r)):.2f})"
        raise IdentificationError(msg)
    tau = 1.5 * (t63 - t28)  # (7a)
    k = y_inf / u_inf  # (7b)
    dead = max(0.0, t63 - tau - t_step)
    rms = _rms(tp - t_step, yy[post] - y0, y_inf, tau, dead)
    tau0 = max(t63 - t_step, 1e-6)  # no dead time: all of the delay in the lag
    k1, tau1 = table1(axis)
    return AxisFit(axis, k, tau, dead, u_inf, y_inf + y0, rms, tau0, _rms(tp - t_step, yy[post] - y0, y_inf, tau0, 0.0),
                   _rms(tp - t_step, yy[post] - y0, k1 * u_inf, tau1, 0.0))


def _rms(dt: NDArray[np.float64], dy: NDArray[np.float64], y_inf: float, tau: float, dead: float) -> float:
    """RMS of the response minus a first-order lag with dead time reaching y_inf."""
    model = np.where(dt < dead, 0.0, 1.0 - np.exp(-(dt - dead) / max(tau, 1e-9)))
    return float(np.sqrt(np.mean((dy - y_inf * model) ** 2)))


def table1(axis: str) -> tuple[float, float]:
    """Table 1's k_i, tau_i for the axis (what the MPC flies with unless told otherwise)."""
    from gcs.mpc.config import ModelGains  # noqa: PLC0415

    base, i = ModelGains(), AXES.index(axis) if axis in AXES else 0
    return base.k[i], base.tau_s[i]


def fit_records(axis: str, records: Sequence[StepRecord]) -> AxisFit:
    """`fit_step_response` on a list of (t, u, y) records (`IdentificationError` when there are none)."""
    if not records:
        msg = f"identify {axis}: no samples were recorded"
        raise IdentificationError(msg)
    t, u, y = (np.array(c) for c in zip(*records, strict=True))
    return fit_step_response(t, u, y, axis)
