"""Obstacle ellipses and the choice of the N_o nearest ones for the parameter vector z (5).

An obstacle is an axis-aligned ellipse in the world xy plane with full axes (o_sx, o_sy), as in (28).
Nearness is the Euclidean distance from the vehicle to the ellipse boundary (negative inside), not to
its centre, so a long wall beside the vehicle wins over a small pillar whose centre is closer.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["DUMMY_DISTANCE_M", "Ellipse", "distance_to_ellipse", "select_obstacles"]

# Padding slots sit this far from the vehicle: (29) is then exactly 0 in double precision.
DUMMY_DISTANCE_M = 100.0


@dataclass(frozen=True, slots=True)
class Ellipse:
    """Axis-aligned obstacle ellipse: centre (x_m, y_m) in ENU, full axes (sx_m, sy_m) along x and y."""

    x_m: float
    y_m: float
    sx_m: float
    sy_m: float

    def __post_init__(self) -> None:
        if not (self.sx_m > 0.0 and self.sy_m > 0.0):
            msg = f"Ellipse: full axes must be > 0 m (got sx_m={self.sx_m}, sy_m={self.sy_m})"
            raise ValueError(msg)

    def inflated(self, radius_m: float) -> Ellipse:
        """The ellipse grown by a body radius on every side (each semi-axis + radius_m)."""
        return Ellipse(self.x_m, self.y_m, self.sx_m + 2.0 * radius_m, self.sy_m + 2.0 * radius_m)

    def value(self, x_m: float, y_m: float) -> float:
        """Left side of (28): < 1 inside."""
        return ((x_m - self.x_m) / (0.5 * self.sx_m)) ** 2 + ((y_m - self.y_m) / (0.5 * self.sy_m)) ** 2

    def as_tuple(self) -> tuple[float, float, float, float]:
        """(o_x, o_y, o_sx, o_sy) as in (5)."""
        return (self.x_m, self.y_m, self.sx_m, self.sy_m)


def distance_to_ellipse(e: Ellipse, x_m: float, y_m: float) -> float:
    """Signed Euclidean distance from (x, y) to the ellipse boundary [m], negative inside.

    Eberly's method: the closest boundary point of the first-quadrant-folded problem solves
    F(t) = (a u / (t + a^2))^2 + (b v / (t + b^2))^2 - 1 = 0, F convex and decreasing for t > -b^2.
    Newton from the lower bound t0 = max(a u - a^2, b v - b^2) (F(t0) >= 0) climbs monotonically to
    the root (tangents of a convex function stay below it): 5-10 steps instead of 100 bisections
    (up to ~60 just off the major axis inside), the same t to rounding (this runs for every obstacle on every MPC tick and descent check).
    """
    a, b = 0.5 * e.sx_m, 0.5 * e.sy_m
    u, v = abs(x_m - e.x_m), abs(y_m - e.y_m)
    swap = a < b
    if swap:  # work with a >= b
        a, b, u, v = b, a, v, u
    inside = (u / a) ** 2 + (v / b) ** 2 < 1.0
    if v < 1e-9:  # on the major axis (distance is 1-Lipschitz: error <= v): the vertex or the evolute point
        if u < (a * a - b * b) / a:
            xe = a * a * u / (a * a - b * b)
            ye = b * math.sqrt(max(0.0, 1.0 - (xe / a) ** 2))
        else:
            xe, ye = a, 0.0
    else:
        a2, b2, au, bv = a * a, b * b, a * u, b * v
        t = max(au - a2, bv - b2)
        for _ in range(200):  # near the major axis inside, t + b^2 starts tiny and grows x1.5 a step
            pa, qb = au / (t + a2), bv / (t + b2)
            f = pa * pa + qb * qb - 1.0
            if f <= 0.0:
                break
            step = f / (2.0 * (pa * pa / (t + a2) + qb * qb / (t + b2)))
            if step <= 1e-15 * (t + b2):
                break
            t += step
        xe, ye = a2 * u / (t + a2), b2 * v / (t + b2)
    d = math.hypot(u - xe, v - ye)
    return -d if inside else d


def select_obstacles(
    obstacles: Iterable[Ellipse], x_m: float, y_m: float, n_o: int, body_radius_m: float = 0.0
) -> list[Ellipse]:
    """The n_o ellipses nearest to (x, y), inflated by body_radius_m, padded with far dummies.

    Returns exactly n_o ellipses, nearest first. Dummies are 1 m x 1 m, DUMMY_DISTANCE_M away
    from the vehicle in distinct directions, so their cost and gradient are zero.
    """
    grown: Sequence[Ellipse] = [o.inflated(body_radius_m) for o in obstacles]
    ranked = sorted(grown, key=lambda o: distance_to_ellipse(o, x_m, y_m))[:n_o]
    for k in range(n_o - len(ranked)):
        ang = 2.0 * math.pi * k / max(1, n_o)
        ranked.append(
            Ellipse(x_m + DUMMY_DISTANCE_M * math.cos(ang), y_m + DUMMY_DISTANCE_M * math.sin(ang), 1.0, 1.0)
        )
    return ranked
