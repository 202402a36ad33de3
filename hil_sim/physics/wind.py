"""Wind on the vehicle (``sim.wind``): a steady ENU vector plus gusts, first-order Gauss-Markov per axis.

Sans-IO, stepped by :class:`~hil_sim.physics.simulation.Simulation` at the control rate with the
simulation's seeded generator (the draws interleave with the load cell's, so a seed gives one run);
the airframe's drag acts on the velocity relative to :attr:`Wind.velocity_m_s`.
"""

from __future__ import annotations

import math

import numpy as np

from aerocommon.types import Vec3
from hil_sim.config.sim import WindConfig

__all__ = ["Wind"]


class Wind:
    """``velocity_m_s`` = steady + gust; the gust decays with ``gust_tau_s`` and is driven by white noise."""

    def __init__(self, config: WindConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._gust = [0.0, 0.0, 0.0]
        st = config.steady_m_s
        self.velocity_m_s: Vec3 = (st[0], st[1], st[2])

    def step(self, dt_s: float) -> None:
        """Advance the gusts by ``dt_s`` (exact discretisation: stationary std ``gust_std_m_s``)."""
        w = self.config
        if w.gust_std_m_s <= 0.0:
            return  # calm or steady: no draw, the generator stays where it is
        a = math.exp(-dt_s / w.gust_tau_s)
        s = w.gust_std_m_s * math.sqrt(1.0 - a * a)
        n = self._rng.normal(0.0, 1.0, 3)
        self._gust = [a * g + s * float(k) for g, k in zip(self._gust, n, strict=True)]
        st = w.steady_m_s
        self.velocity_m_s = (st[0] + self._gust[0], st[1] + self._gust[1], st[2] + self._gust[2])
