"""The parameter vector z of (5) as a typed value, and its packing into P = (x_init, z).

Layout of z (dim 11 + 4 N_o), exactly (5):
  [0:4]  p_ref = (x_ref, y_ref, z_ref, yaw_ref)  ENU m, rad
  [4]    v0     speed reference at the start of the horizon  m/s
  [5]    v_N    speed reference at the end of the horizon    m/s
  [6:9]  p_vis  visual target (also the funnel centre)        ENU m
  [9]    c_lock 1 = perception cost on, yaw reference off; 0 = the reverse (fractions allowed)
  [10]   z_safe safety altitude of the funnel (24)            m
  [11:]  o_i = (o_x, o_y, o_sx, o_sy) for i = 1..N_o, full axes  ENU m
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .obstacles import Ellipse

__all__ = ["FUNNEL_OFF_Z_SAFE_M", "MpcParams", "pack_params"]

# With z_safe this low, c4 of (24) is 0 at any reachable altitude: the funnel is off.
FUNNEL_OFF_Z_SAFE_M = -100.0


@dataclass(frozen=True, slots=True)
class MpcParams:
    """One solve's parameters z of (5). Obstacles must already be the N_o selected slots.

    Use ``gcs.mpc.select_obstacles`` to choose and pad them and ``gcs.mpc.carrot`` for
    p_ref / v0 / v_N; ``TrajectoryMpc.params_for_goal`` does both.
    """

    p_ref_m: tuple[float, float, float]
    yaw_ref_rad: float
    v0_m_s: float
    v_n_m_s: float
    p_vis_m: tuple[float, float, float]
    c_lock: float
    z_safe_m: float
    obstacles: tuple[Ellipse, ...] = field(default_factory=tuple)

    def z_vector(self, n_o: int) -> NDArray[np.float64]:
        """z of (5) for a problem built with n_o obstacle slots."""
        if len(self.obstacles) != n_o:
            msg = (
                f"MpcParams.obstacles: the problem has N_o = {n_o} slots but {len(self.obstacles)} "
                "ellipses were given (use select_obstacles to choose and pad)"
            )
            raise ValueError(msg)
        if not 0.0 <= self.c_lock <= 1.0:
            msg = f"MpcParams.c_lock: must be in [0, 1] (got {self.c_lock})"
            raise ValueError(msg)
        head = [*self.p_ref_m, self.yaw_ref_rad, self.v0_m_s, self.v_n_m_s, *self.p_vis_m, self.c_lock, self.z_safe_m]
        tail = [v for o in self.obstacles for v in o.as_tuple()]
        z = np.array(head + tail, dtype=float)
        if not np.all(np.isfinite(z)):
            msg = f"MpcParams: every entry of z must be finite (got {z.tolist()})"
            raise ValueError(msg)
        return z


def pack_params(x0: NDArray[np.float64], params: MpcParams, n_o: int) -> NDArray[np.float64]:
    """P = (x_init (8), z) as the compiled problem expects it."""
    x = np.asarray(x0, dtype=float).reshape(-1)
    if x.shape != (8,) or not np.all(np.isfinite(x)):
        msg = f"x0: must be 8 finite numbers (x, y, z, yaw, vx, vy, vz, vyaw) (got {x.tolist()})"
        raise ValueError(msg)
    return np.concatenate([x, params.z_vector(n_o)])
