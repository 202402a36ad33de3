"""The jamming gripper in physics: the membrane's contact force (eqs. (1)-(3)) and the grasp constraint.

The membrane is an equivalent of the prismatic joint: 17 rays along -z_body (the centre, two rings of 8) from the housing hard
stop (``travel_m`` above the open membrane's lowest point) find the surface below; the deepest gives
the penetration ``x`` of the open membrane; ``F = UgGripper.force_n(x) + damping * dx/dt`` (compression
only) pushes the body up along z_body and the touched body down, with lateral friction bounded by
mu F_n: a shear spring on the slip since first touch plus viscous damping on the relative velocity
(stiction: a membrane pressed on an object does not creep under a push below the friction limit). When :class:`~hil_sim.physics.gripper.GraspLogic` says attached, a fixed constraint holds the
payload; its reaction along z_body is what the load cell reads (tension negative); when the logic says
dropped/released the constraint is removed.

:class:`MembraneContact` is driven by :class:`~hil_sim.physics.simulation.Simulation` with the vehicle's
pybullet state: :meth:`~MembraneContact.apply` before each physics step,
:meth:`~MembraneContact.read_constraint` after it, :meth:`~MembraneContact.update_grasp` at the
control rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from aerocommon.types import Vec3
from hil_sim.config.sim import SimConfig
from hil_sim.physics.bullet import p
from hil_sim.physics.gripper import GraspLogic, UgGripper
from hil_sim.physics.world import World

__all__ = ["MembraneContact", "equilibrium_penetration"]

# One pybullet ray hit: (body id, link, hit fraction, hit position, hit normal).
_Hit = tuple[int, int, float, tuple[float, float, float], tuple[float, float, float]]
_PATCH_M = 0.002  # rays this close to the deepest penetration share the contact patch

_RAY_EPS_M = 0.002  # rays reach this far below the open membrane to see first touch
_BROADPHASE_MARGIN_M = 0.3  # AABB margin around the membrane for the broadphase query
_BP_REUSE_M = 0.2  # a broadphase answer stays valid while the vehicle moves less than this per axis


def equilibrium_penetration(gripper: UgGripper, travel_m: float, load_n: float) -> float:
    """Penetration x [m] where the open membrane's force (eq. (1)) carries ``load_n`` (bisection)."""
    lo, hi = 0.0, travel_m
    if gripper.force_n(hi) < load_n:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if gripper.force_n(mid) < load_n:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class MembraneContact:
    """Membrane contact and grasp constraint of one vehicle body (see the module docstring).

    Public state, refreshed every physics step: ``penetration_m`` (x of eq. (1), 0 without contact),
    ``contact_force_n`` (membrane force, or the constraint's reaction while attached),
    ``on_ground`` (touching the ground or an obstacle), ``constraint`` (pybullet id while a payload
    is attached), ``first_payload_contact_speed_m_s`` and ``last_touchdown_speed_m_s``.
    """

    def __init__(
        self, client_id: int, vehicle_id: int, world: World, cfg: SimConfig,
        gripper: UgGripper, grasp: GraspLogic, dt_s: float,
    ) -> None:
        self._cid = client_id
        self._vehicle_id = vehicle_id
        self._gripper = gripper
        self._grasp = grasp
        self._dt_s = dt_s
        self._payload_id = world.payload_id
        self._static_ids = world.static_ids
        gm = cfg.gripper_mount
        self._offset_m = gm.membrane_offset_m
        self._travel_m = cfg.gripper.travel_m
        self._ray_len = self._travel_m + _RAY_EPS_M
        # the centre and two rings of 8 (half and 0.9 of the radius): with a cross of 5 a payload under the
        # membrane's rim was missed until the vehicle had sunk past its top, then met all at once (a 62 N
        # sample at 0.04 m/s, 4.4 cm off centre; issue 27)
        self._ray_xy = [(0.0, 0.0)] + [(f * gm.membrane_radius_m * math.cos(k * math.pi / 4),
                                        f * gm.membrane_radius_m * math.sin(k * math.pi / 4))
                                       for f in (0.5, 0.9) for k in range(8)]
        self._radius_m = gm.membrane_radius_m
        self._damping = gm.damping_n_s_m
        self._mu = gm.friction_coefficient
        self._lat_c = gm.lateral_damping_n_s_m
        self._lat_k = gm.lateral_stiffness_n_m
        self._slip = (0.0, 0.0, 0.0)  # shear spring's stretch since first touch (world axes) [m]
        self._ground = world.ground_id is not None
        self._bp_ignore = {vehicle_id}  # bodies the broadphase need not report
        if world.ground_id is not None:
            self._bp_ignore.add(world.ground_id)
        self._bp_cache: tuple[float, float, float, bool] | None = None
        self.penetration_m = 0.0
        self.contact_force_n = 0.0
        self._contact_body: int | None = None
        self._x_prev = 0.0
        self.constraint: int | None = None
        self.on_ground = True
        self._touching = True  # starts resting on its membrane
        self.first_payload_contact_speed_m_s: float | None = None
        self.last_touchdown_speed_m_s: float | None = None

    # -- per physics step ------------------------------------------------------------------------
    def apply(self, pos: Vec3, rot: Sequence[float], vel: Vec3) -> None:
        """Ray-cast the membrane's penetration, apply F_ug (eq. (1)) + damping + lateral friction."""
        px, py, pz = pos
        if not self._surface_possible(px, py, pz, rot[8]):
            self._free(0.0, None)
            return
        best_x, best = self._deepest_hit(pos, rot)
        if best is None or not self._gripper.in_contact(best_x):
            self._free(max(0.0, best_x), None if best is None else int(best[0]))
            return
        self._press(best_x, best, (rot[2], rot[5], rot[8]), vel)

    def _free(self, penetration_m: float, body: int | None) -> None:
        """No membrane contact this step (nothing below, or the shrunken membrane does not reach it)."""
        self.penetration_m = penetration_m
        self._contact_body = body
        if self.constraint is None:
            self.contact_force_n = 0.0
        self._x_prev = penetration_m
        self.on_ground = False
        self._touching = False
        self._slip = (0.0, 0.0, 0.0)

    def _deepest_hit(self, pos: Vec3, r: Sequence[float]) -> tuple[float, _Hit | None]:
        """The rays along -z_body: the deepest penetration x [m] and its pybullet hit (None: no hit)."""
        zx, zy, zz = r[2], r[5], r[8]
        px, py, pz = pos
        top = self._offset_m - self._travel_m
        bottom = self._offset_m + _RAY_EPS_M
        froms, tos = [], []
        for ox, oy in self._ray_xy:
            cx = px + r[0] * ox + r[1] * oy
            cy = py + r[3] * ox + r[4] * oy
            cz = pz + r[6] * ox + r[7] * oy
            froms.append((cx - zx * top, cy - zy * top, cz - zz * top))
            tos.append((cx - zx * bottom, cy - zy * bottom, cz - zz * bottom))
        hits = p.rayTestBatch(froms, tos, physicsClientId=self._cid)
        best_x = -1.0
        best: _Hit | None = None
        found: list[tuple[float, _Hit]] = []
        for h in hits:
            hid = h[0]
            if hid < 0 or hid == self._vehicle_id:
                continue
            if self.constraint is not None and hid == self._payload_id:
                continue  # attached: the payload hangs inside the jammed membrane
            x = self._travel_m - h[2] * self._ray_len
            found.append((x, h))
            if x > best_x:
                best_x, best = x, h
        if best is not None:  # the force acts at the contact patch's centre: the hits within 2 mm of the deepest
            patch = [h[3] for x, h in found if h[0] == best[0] and x > best_x - _PATCH_M]
            c = tuple(sum(q[i] for q in patch) / len(patch) for i in range(3))
            best = (best[0], best[1], best[2], (c[0], c[1], c[2]), best[4])
        return best_x, best

    def _press(self, x: float, hit: _Hit, z_body: Vec3, vel: Vec3) -> None:
        """The membrane presses on ``hit``'s body at penetration ``x``: eq. (1) + damping + friction, both ways."""
        cid = self._cid
        zx, zy, zz = z_body
        body = int(hit[0])
        prev_body = self._contact_body
        # the penetration rate from the relative velocity along -z_body, not from differencing x: x comes
        # from a few rays, and a ray that crosses onto a tilting payload's top jumps x by millimetres in one
        # step (x 40 N s/m: single-sample spikes of 60 N at 0.04 m/s, issue 27)
        xdot = -self._normal_speed(vel, body, z_body) if prev_body == body else 0.0
        if not self._touching:
            # First touch after being free: record the speed along -z_body for the mission summary.
            v = vel
            speed = -(v[0] * zx + v[1] * zy + v[2] * zz)
            if body == self._payload_id and self.first_payload_contact_speed_m_s is None:
                self.first_payload_contact_speed_m_s = speed
            if body in self._static_ids:
                self.last_touchdown_speed_m_s = speed
        self._touching = True
        self._x_prev = x
        self._contact_body = body
        self.penetration_m = x
        fn = self._gripper.force_n(x) + self._damping * xdot
        fn = max(0.0, fn)
        if self.constraint is None:
            self.contact_force_n = fn
        self.on_ground = body in self._static_ids
        if prev_body != body:
            self._slip = (0.0, 0.0, 0.0)
        fx, fy, fz = self._lateral_force(vel, body, z_body, fn)
        fx, fy, fz = fx + zx * fn, fy + zy * fn, fz + zz * fn
        hp = hit[3]
        p.applyExternalForce(self._vehicle_id, -1, (fx, fy, fz), hp, p.WORLD_FRAME, physicsClientId=cid)
        if body not in self._static_ids:
            # External forces do not wake a sleeping body (the payload sleeps at rest, see world.py).
            p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)
            p.applyExternalForce(body, -1, (-fx, -fy, -fz), hp, p.WORLD_FRAME, physicsClientId=cid)

    def _normal_speed(self, vel: Vec3, body: int, z_body: Vec3) -> float:
        """The vehicle's velocity along z_body relative to the touched body (a payload may move) [m/s]."""
        vx, vy, vz = vel
        if body not in self._static_ids:
            (bx, by, bz), _ = p.getBaseVelocity(body, physicsClientId=self._cid)
            vx, vy, vz = vx - bx, vy - by, vz - bz
        return vx * z_body[0] + vy * z_body[1] + vz * z_body[2]

    def _lateral_force(self, vel: Vec3, body: int, z_body: Vec3, fn: float) -> Vec3:
        """Friction on the vehicle in the membrane's plane: shear spring + damper, capped at mu F_n."""
        vx, vy, vz = vel
        if body not in self._static_ids:  # relative to the touched body (a payload may move)
            (bx, by, bz), _ = p.getBaseVelocity(body, physicsClientId=self._cid)
            vx, vy, vz = vx - bx, vy - by, vz - bz
        zx, zy, zz = z_body
        vn = vx * zx + vy * zy + vz * zz
        lx, ly, lz = vx - vn * zx, vy - vn * zy, vz - vn * zz
        sx, sy, sz = self._slip
        sx, sy, sz = sx + lx * self._dt_s, sy + ly * self._dt_s, sz + lz * self._dt_s
        sn = sx * zx + sy * zy + sz * zz  # keep the stretch in the (tilting) membrane plane
        sx, sy, sz = sx - sn * zx, sy - sn * zy, sz - sn * zz
        k, c = self._lat_k, self._lat_c
        fx, fy, fz = -(k * sx + c * lx), -(k * sy + c * ly), -(k * sz + c * lz)
        f = math.sqrt(fx * fx + fy * fy + fz * fz)
        cap = self._mu * fn
        if f > cap:  # sliding: the force is the friction limit, the spring keeps only what it carries
            a = cap / f
            fx, fy, fz = a * fx, a * fy, a * fz
            if k > 0.0:
                s_len = math.sqrt(sx * sx + sy * sy + sz * sz)
                s_cap = cap / k
                if s_len > s_cap:
                    b = s_cap / s_len
                    sx, sy, sz = b * sx, b * sy, b * sz
        self._slip = (sx, sy, sz)
        return fx, fy, fz

    def read_constraint(self, rot: Sequence[float]) -> None:
        """After a physics step: while attached, the load is the constraint's reaction along z_body."""
        if self.constraint is not None:
            fz = p.getConstraintState(self.constraint, physicsClientId=self._cid)
            r = rot
            # Reaction on the vehicle (parent) in world axes, projected on z_body: tension < 0.
            self.contact_force_n = fz[0] * r[2] + fz[1] * r[5] + fz[2] * r[8]

    def _surface_possible(self, px: float, py: float, pz: float, zz: float) -> bool:
        """Cheap broadphase: can anything be under the membrane? (Saves the ray batch in free flight.)

        The ground plane is checked analytically; other bodies with a pybullet AABB query around the
        membrane, cached while the vehicle stays within ``_BP_REUSE_M`` of the query point.
        """
        if self._ground and pz - zz * self._offset_m < _BROADPHASE_MARGIN_M:
            return True
        c = self._bp_cache
        reuse = _BP_REUSE_M
        if c is not None and abs(px - c[0]) < reuse and abs(py - c[1]) < reuse and abs(pz - c[2]) < reuse:
            return c[3]
        m = _BROADPHASE_MARGIN_M + self._radius_m
        lo_z = pz - self._offset_m - _RAY_EPS_M - _BROADPHASE_MARGIN_M
        hi_z = pz - self._offset_m + self._travel_m + _BROADPHASE_MARGIN_M
        found = p.getOverlappingObjects(
            [px - m, py - m, lo_z], [px + m, py + m, hi_z], physicsClientId=self._cid
        )
        ignore = self._bp_ignore
        if self.constraint is not None and self._payload_id is not None:
            ignore = ignore | {self._payload_id}  # the rays skip an attached payload anyway
        possible = any(b not in ignore for b, _ in found) if found else False
        self._bp_cache = (px, py, pz, possible)
        return possible

    # -- at the control rate ---------------------------------------------------------------------
    def update_grasp(self, t_s: float, pos: Vec3, orn: Sequence[float]) -> None:
        """Ask the grasp logic whether the payload is held; attach or release the constraint."""
        in_contact = self._contact_body == self._payload_id and self._payload_id is not None
        if self.constraint is not None:
            in_contact = True
        attached = self._grasp.update(
            t_s, in_contact, self.contact_force_n, self._gripper.state, self._gripper.close_commanded
        )
        if attached and self.constraint is None and self._payload_id is not None:
            self._attach(pos, orn)
        elif not attached and self.constraint is not None:
            p.removeConstraint(self.constraint, physicsClientId=self._cid)
            self.constraint = None
            self.contact_force_n = 0.0

    def _attach(self, pos: Vec3, orn: Sequence[float]) -> None:
        cid = self._cid
        p.changeDynamics(self._payload_id, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)
        ppos, porn = p.getBasePositionAndOrientation(self._payload_id, physicsClientId=cid)
        inv_pos, inv_orn = p.invertTransform(pos, orn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, ppos, porn)
        self.constraint = p.createConstraint(
            self._vehicle_id, -1, self._payload_id, -1, p.JOINT_FIXED, [0.0, 0.0, 0.0],
            rel_pos, [0.0, 0.0, 0.0], parentFrameOrientation=rel_orn, physicsClientId=cid,
        )
        p.changeConstraint(self.constraint, maxForce=1e4, physicsClientId=cid)
