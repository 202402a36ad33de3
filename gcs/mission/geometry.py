"""Plane geometry of the mission's obstacle ellipses (paper eq. (28)) and a reachability check.

The mission file's checks (`schema.py`: nothing inside an obstacle, payload and drop-off reachable)
and the planner's hull clearance (`gcs.planner.context.Site`) both use it.

Obstacles are axis-aligned ellipses in the world xy-plane (ENU), given by centre and semi-axes
(the paper's o_sx, o_sy are full axes: o_sx = 2 a). A point is inside when
(dx/a)^2 + (dy/b)^2 < 1, eq. (28). Inflating by the body radius r_B adds r_B to each semi-axis
(the paper adds it to the full axes; see docs/deviations.md).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

__all__ = ["ClearanceMeter", "Ellipse", "ellipse_distance", "ellipse_level", "inside_any", "reachable"]

Ellipse = tuple[tuple[float, float], tuple[float, float]]  # ((cx, cy), (a, b))

_THETA = np.linspace(0.0, 2.0 * np.pi, 721)


def ellipse_level(p_xy: Sequence[float], center: Sequence[float], semi_axes: Sequence[float],
                  inflate_m: float = 0.0) -> float:
    """Left side of eq. (28): < 1 inside, 1 on the boundary, > 1 outside."""
    a = semi_axes[0] + inflate_m
    b = semi_axes[1] + inflate_m
    return ((p_xy[0] - center[0]) / a) ** 2 + ((p_xy[1] - center[1]) / b) ** 2


def inside_any(p_xy: Sequence[float], ellipses: Iterable[Ellipse], inflate_m: float = 0.0) -> int | None:
    """Index of the first ellipse containing p_xy (after inflation), or None."""
    for i, (c, ax) in enumerate(ellipses):
        if ellipse_level(p_xy, c, ax, inflate_m) < 1.0:
            return i
    return None


def ellipse_distance(p_xy: Sequence[float], center: Sequence[float], semi_axes: Sequence[float]) -> float:
    """Euclidean distance from p_xy to the ellipse boundary; negative inside (sampled, ~mm accurate)."""
    bx = center[0] + semi_axes[0] * np.cos(_THETA)
    by = center[1] + semi_axes[1] * np.sin(_THETA)
    d = float(np.min(np.hypot(bx - p_xy[0], by - p_xy[1])))
    return -d if ellipse_level(p_xy, center, semi_axes) < 1.0 else d


class ClearanceMeter:
    """Distance from a point to the nearest of many ellipse boundaries, all at once (sampled)."""

    def __init__(self, ellipses: Sequence[Ellipse], samples: int = 361) -> None:
        th = np.linspace(0.0, 2.0 * np.pi, samples)
        self._c = np.array([c for c, _ in ellipses], dtype=float).reshape(-1, 2)
        self._ax = np.array([ax for _, ax in ellipses], dtype=float).reshape(-1, 2)
        self._bx = (self._c[:, :1] + self._ax[:, :1] * np.cos(th)).ravel()
        self._by = (self._c[:, 1:] + self._ax[:, 1:] * np.sin(th)).ravel()

    def distance(self, p_xy: Sequence[float]) -> float:
        """Signed distance to the nearest boundary [m]; negative inside an ellipse; inf without any."""
        if self._c.size == 0:
            return float("inf")
        d = float(np.min(np.hypot(self._bx - p_xy[0], self._by - p_xy[1])))
        inside = (((p_xy[0] - self._c[:, 0]) / self._ax[:, 0]) ** 2
                  + ((p_xy[1] - self._c[:, 1]) / self._ax[:, 1]) ** 2 < 1.0).any()
        return -d if inside else d


def reachable(start_xy: Sequence[float], goals_xy: Sequence[Sequence[float]], ellipses: Sequence[Ellipse],
              inflate_m: float, resolution_m: float = 0.1, margin_m: float = 3.0) -> list[bool]:
    """Whether each goal can be reached from start in the plane without entering an inflated ellipse.

    A 4-connected flood fill on a grid around all points and obstacles. The goals themselves may lie
    in free space only (callers check containment first, with a clearer message).
    """
    pts = np.array([start_xy, *goals_xy], dtype=float)
    lo = pts.min(axis=0) - margin_m
    hi = pts.max(axis=0) + margin_m
    for c, ax in ellipses:
        lo = np.minimum(lo, np.array(c) - np.array(ax) - margin_m)
        hi = np.maximum(hi, np.array(c) + np.array(ax) + margin_m)
    nx = int(np.ceil((hi[0] - lo[0]) / resolution_m)) + 1
    ny = int(np.ceil((hi[1] - lo[1]) / resolution_m)) + 1
    xs = lo[0] + resolution_m * np.arange(nx)
    ys = lo[1] + resolution_m * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    blocked = np.zeros((nx, ny), dtype=bool)
    for c, ax in ellipses:
        blocked |= ((gx - c[0]) / (ax[0] + inflate_m)) ** 2 + ((gy - c[1]) / (ax[1] + inflate_m)) ** 2 < 1.0

    def cell(p: np.ndarray) -> tuple[int, int]:
        return int(round((p[0] - lo[0]) / resolution_m)), int(round((p[1] - lo[1]) / resolution_m))

    start = cell(pts[0])
    seen = np.zeros_like(blocked)
    seen[start] = True
    blocked[start] = False
    queue = deque([start])
    while queue:
        i, j = queue.popleft()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            k, m = i + di, j + dj
            if 0 <= k < nx and 0 <= m < ny and not seen[k, m] and not blocked[k, m]:
                seen[k, m] = True
                queue.append((k, m))
    out = []
    for g in pts[1:]:
        k, m = cell(g)
        # the goal cell itself may be marked blocked by discretisation; accept a free neighbour
        near = seen[max(k - 1, 0):k + 2, max(m - 1, 0):m + 2]
        out.append(bool(near.any()))
    return out
