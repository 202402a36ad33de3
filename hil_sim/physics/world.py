"""The pybullet world built from a mission's ``sim:`` section: ground, obstacles, payload, drop-off marker.

Every pybullet call passes ``physicsClientId`` explicitly so several worlds can live in one process.
World frame ENU (pybullet's z is up, as ENU). :func:`vehicle_body` adds the vehicle's rigid body (hull and
gripper housing) standing on its membrane; :mod:`hil_sim.physics.simulation` calls both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hil_sim.config.sim import BoxObstacle, CylinderObstacle, SimConfig
from hil_sim.physics.bullet import p

__all__ = ["ObstacleBody", "World", "vehicle_body"]


@dataclass(frozen=True, slots=True)
class ObstacleBody:
    """A static obstacle's pybullet body id and its name from the config."""

    body_id: int
    name: str


@dataclass(slots=True)
class World:
    """Handles of everything that :func:`World.build` put into a pybullet client."""

    client_id: int
    ground_id: int | None
    obstacles: list[ObstacleBody] = field(default_factory=list)
    payload_id: int | None = None
    dropoff_id: int | None = None

    @property
    def obstacle_ids(self) -> set[int]:
        """Body ids of the static obstacles (what collisions and clearance are counted against)."""
        return {o.body_id for o in self.obstacles}

    @property
    def static_ids(self) -> set[int]:
        """Ground and obstacles: what the vehicle may stand on."""
        ids = self.obstacle_ids
        if self.ground_id is not None:
            ids.add(self.ground_id)
        return ids

    def obstacle_name(self, body_id: int) -> str | None:
        for o in self.obstacles:
            if o.body_id == body_id:
                return o.name
        return None

    @classmethod
    def build(cls, client_id: int, config: SimConfig) -> World:
        """Create the static scenery, the payload and the drop-off marker in ``client_id``."""
        cid = client_id
        ground_id = None
        g = config.world.ground
        if g.enabled:
            col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
            vis = p.createVisualShape(
                p.GEOM_BOX, halfExtents=[200.0, 200.0, 0.001], rgbaColor=list(g.color_rgba),
                visualFramePosition=[0.0, 0.0, -0.001], physicsClientId=cid,
            )
            ground_id = p.createMultiBody(0.0, col, vis, physicsClientId=cid)
            p.changeDynamics(ground_id, -1, lateralFriction=g.lateral_friction, physicsClientId=cid)
        world = cls(client_id=cid, ground_id=ground_id)
        for ob in config.world.obstacles:
            world.obstacles.append(ObstacleBody(_add_obstacle(cid, ob), ob.name))
        pl = config.payload
        if pl.enabled:
            r, h = pl.diameter_m / 2.0, pl.height_m
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h, physicsClientId=cid)
            vis = p.createVisualShape(
                p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=list(pl.color_rgba), physicsClientId=cid
            )
            x, y, z = pl.position_m
            world.payload_id = p.createMultiBody(
                pl.mass_kg, col, vis, basePosition=[x, y, z + h / 2.0], physicsClientId=cid
            )
            # Sleeping at rest halves the step cost of a payload standing on the ground; whoever
            # pushes it with an external force must wake it (hil_sim.physics.membrane does).
            # Bullet's rolling friction is a lever arm [m] (torque = it x normal force): c_rr x radius
            p.changeDynamics(
                world.payload_id, -1, lateralFriction=pl.lateral_friction, linearDamping=0.0,
                angularDamping=0.0, rollingFriction=pl.rolling_resistance * r,
                activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=cid,
            )
        d = config.dropoff
        if d.enabled:
            vis = p.createVisualShape(
                p.GEOM_CYLINDER, radius=d.radius_m, length=0.002, rgbaColor=list(d.color_rgba),
                physicsClientId=cid,
            )
            x, y, z = d.position_m
            world.dropoff_id = p.createMultiBody(
                0.0, -1, vis, basePosition=[x, y, z + 0.001], physicsClientId=cid
            )
        return world


def _add_obstacle(cid: int, ob: BoxObstacle | CylinderObstacle) -> int:
    if isinstance(ob, BoxObstacle):
        half = [s / 2.0 for s in ob.size_m]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=list(ob.color_rgba), physicsClientId=cid
        )
        orn = p.getQuaternionFromEuler([0.0, 0.0, ob.yaw_rad])
    else:
        col = p.createCollisionShape(
            p.GEOM_CYLINDER, radius=ob.radius_m, height=ob.height_m, physicsClientId=cid
        )
        vis = p.createVisualShape(
            p.GEOM_CYLINDER, radius=ob.radius_m, length=ob.height_m, rgbaColor=list(ob.color_rgba),
            physicsClientId=cid,
        )
        orn = [0.0, 0.0, 0.0, 1.0]
    return int(p.createMultiBody(
        0.0, col, vis, basePosition=list(ob.position_m), baseOrientation=orn, physicsClientId=cid
    ))


def vehicle_body(cid: int, config: SimConfig, rest_penetration_m: float) -> int:
    """The vehicle's body: hull and gripper housing (collision), plus the membrane (visual only; its
    contact is :mod:`hil_sim.physics.membrane`'s rays), resting on the membrane pressed ``rest_penetration_m``."""
    v, mount = config.vehicle, config.gripper_mount
    offset_m, travel_m = mount.membrane_offset_m, config.gripper.travel_m
    hull_z = 0.0
    housing_bottom = -(offset_m - travel_m)
    housing_h = max(0.005, -housing_bottom - v.hull_height_m / 2.0)
    col = p.createCollisionShapeArray(
        [p.GEOM_CYLINDER, p.GEOM_CYLINDER],
        radii=[v.hull_radius_m, mount.membrane_radius_m],
        lengths=[v.hull_height_m, housing_h],
        collisionFramePositions=[[0.0, 0.0, hull_z], [0.0, 0.0, housing_bottom + housing_h / 2.0]],
        physicsClientId=cid,
    )
    vis = p.createVisualShapeArray(
        [p.GEOM_CYLINDER, p.GEOM_CYLINDER, p.GEOM_SPHERE],
        radii=[v.hull_radius_m, mount.membrane_radius_m, 0.0375],
        lengths=[0.02, housing_h, 0.0],
        rgbaColors=[[0.15, 0.15, 0.15, 1.0], [0.3, 0.3, 0.8, 1.0], [0.9, 0.6, 0.2, 1.0]],
        visualFramePositions=[
            [0.0, 0.0, 0.0],
            [0.0, 0.0, housing_bottom + housing_h / 2.0],
            [0.0, 0.0, -offset_m + 0.0375],
        ],
        physicsClientId=cid,
    )
    sx, sy, sz = v.start_position_m
    z0 = sz + offset_m - rest_penetration_m
    orn = p.getQuaternionFromEuler([0.0, 0.0, v.start_yaw_rad])
    body = p.createMultiBody(
        v.mass_kg, col, vis, basePosition=[sx, sy, z0], baseOrientation=orn, physicsClientId=cid
    )
    p.changeDynamics(
        body, -1, localInertiaDiagonal=list(v.inertia_kg_m2), linearDamping=0.0, angularDamping=0.0,
        lateralFriction=0.8, physicsClientId=cid,
    )
    return int(body)
