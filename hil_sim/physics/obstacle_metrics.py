"""Truth for judging a run: vehicle-obstacle collisions and the clearance to the nearest obstacle.

Read only by the mission summary and tests (control never sees it). Driven by
:class:`~hil_sim.physics.simulation.Simulation`: :meth:`ObstacleMetrics.update_collisions` at the control
rate, :meth:`ObstacleMetrics.update_clearance` at ``physics.clearance_hz``. The ground and the payload
are not obstacles; a world without obstacles counts nothing and keeps the clearance at infinity.
"""

from __future__ import annotations

import math

from aerocommon.types import Vec3
from hil_sim.config.sim import PhysicsConfig
from hil_sim.physics.bullet import p

__all__ = ["ObstacleMetrics"]


class ObstacleMetrics:
    """``collisions`` (new contacts, debounced), ``clearance_m`` (latest) and ``min_clearance_m``.

    Args:
        client_id: pybullet client.
        vehicle_id: the vehicle's body id.
        obstacle_ids: body ids of the static obstacles.
        physics: debounce time and clearance search range.
    """

    def __init__(self, client_id: int, vehicle_id: int, obstacle_ids: set[int], physics: PhysicsConfig) -> None:
        self._cid = client_id
        self._vehicle_id = vehicle_id
        self._obstacle_ids = obstacle_ids
        self._debounce_s = physics.collision_debounce_s
        self._range_m = physics.clearance_range_m
        self.collisions = 0
        self._last_hit_t_s = -math.inf
        self.min_clearance_m = math.inf
        self.clearance_m = math.inf

    def update_collisions(self, t_s: float) -> None:
        """Count a new collision when the vehicle touches an obstacle after the debounce window."""
        if not self._obstacle_ids:
            return
        hit = any(
            c[2] in self._obstacle_ids
            for c in p.getContactPoints(bodyA=self._vehicle_id, physicsClientId=self._cid)
        )
        if hit:
            # Bounces within the debounce window belong to the same collision.
            if t_s - self._last_hit_t_s > self._debounce_s:
                self.collisions += 1
            self._last_hit_t_s = t_s

    def update_clearance(self, pos: Vec3) -> None:
        """Hull-to-obstacle distance within the search range of the vehicle at ``pos`` (inf if none)."""
        if not self._obstacle_ids:
            return
        cid, rng = self._cid, self._range_m
        px, py, pz = pos
        cand = p.getOverlappingObjects(
            [px - rng, py - rng, pz - rng], [px + rng, py + rng, pz + rng], physicsClientId=cid
        )
        nearest = math.inf
        for body, _link in cand or ():
            if body in self._obstacle_ids:
                for pt in p.getClosestPoints(self._vehicle_id, body, rng, physicsClientId=cid):
                    nearest = min(nearest, max(0.0, pt[8]))
        self.clearance_m = nearest
        self.min_clearance_m = min(self.min_clearance_m, nearest)
