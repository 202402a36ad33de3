"""Carrot chasing (44)-(47): bound the tracking cost by feeding a virtual reference.

The unbounded tracking term (23) would otherwise dominate the soft constraints (perception,
funnel, repulsion) when the goal is far. The carrot is 3-D (xyz); the yaw reference passes through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Carrot", "carrot"]


@dataclass(frozen=True, slots=True)
class Carrot:
    """Virtual reference p_ref,virt (ENU, m) and the speed profile ends v0, v_N (m/s)."""

    p_ref_m: tuple[float, float, float]
    v0_m_s: float
    v_n_m_s: float


def carrot(p_m: ArrayLike, goal_m: ArrayLike, w_max_m: float, v_max_m_s: float) -> Carrot:
    """(44)-(47) for the vehicle at p_m chasing goal_m (both ENU xyz, m).

    Args:
        p_m: current position.
        goal_m: the real goal.
        w_max_m: (44c) N * T_s * v_max, the farthest the carrot may be.
        v_max_m_s: cruise speed v_max.
    """
    if w_max_m <= 0.0:
        msg = f"carrot: w_max_m must be > 0 m (got {w_max_m})"
        raise ValueError(msg)
    p = np.asarray(p_m, dtype=float)[:3]
    w = np.asarray(goal_m, dtype=float)[:3] - p  # (44a)
    dist = float(np.linalg.norm(w))
    if dist > w_max_m:  # (44b)
        w = w * (w_max_m / dist)
        dist = w_max_m
    alpha = dist / w_max_m  # (47)
    v0 = alpha * v_max_m_s  # (45)
    v_n = 0.0 if dist < w_max_m else v_max_m_s  # (46)
    ref = p + w
    return Carrot((float(ref[0]), float(ref[1]), float(ref[2])), v0, v_n)
