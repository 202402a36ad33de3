"""The simulated vehicle in its world: pybullet physics + airframe + flight stack + jamming gripper.

Public API (stable; hil_sim's autopilot and the benchmarks code against it)
--------------------------------------------------------------------------
``sim = Simulation(sim_config: SimConfig, seed: int = 0, *, egl: bool | None = None)`` builds a
pybullet DIRECT world; ``egl`` loads pybullet's EGL renderer plugin first (default: unless
``sim_config.camera.renderer == "tiny"``; costs ~0.7 s; pass ``egl=False`` when no camera is rendered).

* ``sim.step() -> None``            one physics step (``sim.dt_s`` = 1 / physics_hz); the flight stack
                                     runs every ``physics_hz / control_hz`` steps.
* ``sim.step_for(duration_s)``      steps until ``t_s`` has advanced by ``duration_s``.
* ``sim.t_s: float``                vehicle time [s] since start (0 at construction).
* ``sim.truth() -> Truth``          frozen snapshot: ``t_s``, ``position_m`` (ENU, body origin),
                                     ``velocity_m_s`` (ENU), ``q_wxyz`` (world ENU <- body FLU),
                                     ``rates_flu_rad_s``, ``acceleration_m_s2`` (ENU dv/dt; gravity not
                                     included: specific force = a - g), ``on_ground`` (touching ground/obstacle),
                                     ``landed`` (flight stack's land detector), ``armed``,
                                     ``membrane_bottom_m`` (ENU, open membrane's lowest point).
* ``sim.flight: FlightStack``       ``arm()``, ``disarm()``, ``set_setpoint(TrajectorySetpoint |
                                     AttitudeSetpoint | IdleSetpoint)``, ``armed``, ``landed``,
                                     ``hover_thrust`` (MPC_THR_HOVER), ``thrust_norm``,
                                     ``attitude_sp_wxyz``, ``velocity_sp_m_s`` (see flight_stack.py).
* ``sim.gripper: UgGripper``        model state: ``beta``, ``state``, ``close_commanded``.
* ``sim.gripper_command(close: bool)``  CLOSE (jam) / OPEN (release).
* ``sim.load_cell_n() -> float``    latest 100 Hz load-cell sample [N], compression positive.
* ``sim.load_cell_sample_t_s``      vehicle time of that sample [s]; ``sim.tare()`` zeroes it.
* ``sim.contact_force_n``           true membrane force this step [N] (no noise; for logs/tests).
* ``sim.penetration_m``             open-membrane penetration x of eq. (1) [m] (0 without contact).
* ``sim.payload_attached: bool``;  ``sim.payload_pose() -> (position_m ENU of its centre, q_wxyz)``.
* ``sim.collisions: int``           count of new vehicle-obstacle contacts (ground/payload excluded).
* ``sim.min_clearance_m: float``    min hull-to-obstacle distance so far (inf if none within range);
                                     ``sim.clearance_m`` the latest one (20 Hz, within 5 m).
* ``sim.grasp_event: str | None``   last grasp-logic event ("attached", "released", "dropped: ...").
* ``sim.first_payload_contact_speed_m_s``  speed along -z_body when the membrane first touched the
                                     payload [m/s] (None before); ``sim.last_touchdown_speed_m_s`` the
                                     same for the latest touchdown on the ground or an obstacle.
* ``sim.client_id``, ``sim.world``  pybullet client and body ids (for the camera).
* ``sim.camera_pose(spec)`` and ``sim.render_camera(spec=None, t_us=None)`` -> CameraFrame.
* ``sim.close()``                   disconnects pybullet (also on garbage collection).

Gripper in physics (eqs. (1)-(3))
---------------------------------
The membrane is an equivalent of the prismatic joint: five rays along -z_body from the housing hard
stop (``travel_m`` above the open membrane's lowest point) find the surface below; the deepest gives
the penetration ``x`` of the open membrane; ``F = UgGripper.force_n(x) + damping * dx/dt`` (compression
only) pushes the body up along z_body and the touched body down, with a bounded viscous lateral
friction. When :class:`~hil_sim.gripper.GraspLogic` says attached, a fixed constraint holds the
payload; its reaction along z_body is what the load cell reads (tension negative); when the logic says
dropped/released the constraint is removed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p

from hil_sim.airframe import Airframe
from hil_sim.config import SimConfig
from hil_sim.flight_stack import FlightStack
from hil_sim.gripper import GraspLogic, UgGripper
from hil_sim.sensors import LoadCell
from hil_sim.world import World

__all__ = ["Simulation", "Truth"]

Vec3 = tuple[float, float, float]
_RAY_EPS_M = 0.002  # rays reach this far below the open membrane to see first touch
_BROADPHASE_MARGIN_M = 0.3  # AABB margin around the membrane for the broadphase query
_BP_REUSE_M = 0.2  # a broadphase answer stays valid while the vehicle moves less than this per axis


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground-truth vehicle state at ``t_s`` (world ENU, body FLU)."""

    t_s: float
    position_m: Vec3
    velocity_m_s: Vec3
    q_wxyz: tuple[float, float, float, float]
    rates_flu_rad_s: Vec3
    acceleration_m_s2: Vec3
    on_ground: bool
    landed: bool
    armed: bool
    membrane_bottom_m: Vec3


class Simulation:
    """See the module docstring for the API."""

    def __init__(
        self, sim_config: SimConfig | None = None, seed: int = 0, *, egl: bool | None = None
    ) -> None:
        cfg = sim_config if sim_config is not None else SimConfig()
        self.config = cfg
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        ph = cfg.physics
        self.dt_s = 1.0 / ph.physics_hz
        self._control_every = ph.physics_hz // ph.control_hz
        self._clear_every = max(1, round(ph.physics_hz / ph.clearance_hz))
        self._step_count = 0
        self.t_s = 0.0
        self._closed = True  # until connected: close() and __del__ have nothing to do
        self.egl_loaded = False
        self.client_id = p.connect(p.DIRECT)
        self._closed = False
        cid = self.client_id
        # The EGL renderer plugin must be loaded before any body exists (hil_sim.camera); ~0.7 s.
        if egl is None:
            egl = cfg.camera.renderer != "tiny"
        if egl:
            from hil_sim.camera import load_egl_plugin

            self.egl_loaded = load_egl_plugin(cid)
        p.setGravity(0.0, 0.0, -ph.gravity_m_s2, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt_s, numSolverIterations=ph.solver_iterations, physicsClientId=cid
        )
        self.world = World.build(cid, cfg)
        self._payload_id = self.world.payload_id
        self._static_ids = self.world.static_ids
        self._obstacle_ids = self.world.obstacle_ids

        # Models.
        self.gripper = UgGripper(cfg.gripper)
        self.grasp = GraspLogic(cfg.gripper)
        self.airframe = Airframe(cfg.vehicle, self.dt_s)
        self.flight = FlightStack(cfg.vehicle, cfg.flight_stack, ph.gravity_m_s2)
        self.load_cell = LoadCell(cfg.load_cell, self._rng)
        gm = cfg.gripper_mount
        self._offset_m = gm.membrane_offset_m
        self._travel_m = cfg.gripper.travel_m
        self._ray_len = self._travel_m + _RAY_EPS_M
        rr = 0.5 * gm.membrane_radius_m
        self._ray_xy = [(0.0, 0.0), (rr, 0.0), (-rr, 0.0), (0.0, rr), (0.0, -rr)]
        self._damping = gm.damping_n_s_m
        self._mu = gm.friction_coefficient
        self._lat_c = gm.lateral_damping_n_s_m

        self.vehicle_id = self._make_vehicle()
        self._ground = self.world.ground_id is not None
        self._bp_ignore = {self.vehicle_id} | ({self.world.ground_id} if self._ground else set())
        self._bp_cache: tuple[float, float, float, bool] | None = None
        # Wind (Gauss-Markov gusts, updated at the control rate).
        self._wind_steady = cfg.wind.steady_m_s
        self._gust = [0.0, 0.0, 0.0]
        self.wind_m_s: Vec3 = tuple(cfg.wind.steady_m_s)  # type: ignore[assignment]
        # Contact / summary state.
        self.penetration_m = 0.0
        self.contact_force_n = 0.0
        self._contact_body: int | None = None
        self._x_prev = 0.0
        self._constraint: int | None = None
        self.collisions = 0
        self._last_hit_t_s = -math.inf
        self.min_clearance_m = math.inf
        self.clearance_m = math.inf
        self.on_ground = True
        self._touching = True  # starts resting on its membrane
        self.first_payload_contact_speed_m_s: float | None = None
        self.last_touchdown_speed_m_s: float | None = None
        self._acc: Vec3 = (0.0, 0.0, 0.0)
        self._v_prev: Vec3 = (0.0, 0.0, 0.0)
        self._camera: Any = None
        self._read_state()

    # -- construction -------------------------------------------------------------------------
    def _make_vehicle(self) -> int:
        cid, v = self.client_id, self.config.vehicle
        hull_z = 0.0
        housing_bottom = -(self._offset_m - self._travel_m)
        housing_h = max(0.005, -housing_bottom - v.hull_height_m / 2.0)
        col = p.createCollisionShapeArray(
            [p.GEOM_CYLINDER, p.GEOM_CYLINDER],
            radii=[v.hull_radius_m, self.config.gripper_mount.membrane_radius_m],
            lengths=[v.hull_height_m, housing_h],
            collisionFramePositions=[[0.0, 0.0, hull_z], [0.0, 0.0, housing_bottom + housing_h / 2.0]],
            physicsClientId=cid,
        )
        vis = p.createVisualShapeArray(
            [p.GEOM_CYLINDER, p.GEOM_CYLINDER, p.GEOM_SPHERE],
            radii=[v.hull_radius_m, self.config.gripper_mount.membrane_radius_m, 0.0375],
            lengths=[0.02, housing_h, 0.0],
            rgbaColors=[[0.15, 0.15, 0.15, 1.0], [0.3, 0.3, 0.8, 1.0], [0.9, 0.6, 0.2, 1.0]],
            visualFramePositions=[
                [0.0, 0.0, 0.0],
                [0.0, 0.0, housing_bottom + housing_h / 2.0],
                [0.0, 0.0, -self._offset_m + 0.0375],
            ],
            physicsClientId=cid,
        )
        # Start resting on the membrane at the static equilibrium (no bounce on the first step).
        x_eq = self._equilibrium_penetration(v.mass_kg * self.config.physics.gravity_m_s2)
        sx, sy, sz = v.start_position_m
        z0 = sz + self._offset_m - x_eq
        orn = p.getQuaternionFromEuler([0.0, 0.0, v.start_yaw_rad])
        body = p.createMultiBody(
            v.mass_kg, col, vis, basePosition=[sx, sy, z0], baseOrientation=orn, physicsClientId=cid
        )
        p.changeDynamics(
            body, -1, localInertiaDiagonal=list(v.inertia_kg_m2), linearDamping=0.0, angularDamping=0.0,
            lateralFriction=0.8, physicsClientId=cid,
        )
        return body

    def _equilibrium_penetration(self, load_n: float) -> float:
        lo, hi = 0.0, self._travel_m
        if self.gripper.force_n(hi) < load_n:
            return hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self.gripper.force_n(mid) < load_n:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    # -- stepping -----------------------------------------------------------------------------
    def _read_state(self) -> None:
        cid, b = self.client_id, self.vehicle_id
        self._pos, self._orn = p.getBasePositionAndOrientation(b, physicsClientId=cid)
        self._vel, self._angvel = p.getBaseVelocity(b, physicsClientId=cid)
        self._rot = p.getMatrixFromQuaternion(self._orn, physicsClientId=cid)

    def step(self) -> None:
        """Advance one physics step of ``dt_s``."""
        cid, b = self.client_id, self.vehicle_id
        if self._step_count % self._control_every == 0:
            self._control_tick()
        r = self._rot
        zx, zy, zz = r[2], r[5], r[8]
        thrust, tx, ty, tz = self.airframe.step()
        # Linear drag on the air-relative velocity, in body axes.
        wx, wy, wz = self.wind_m_s
        vx, vy, vz = self._vel[0] - wx, self._vel[1] - wy, self._vel[2] - wz
        dx, dy, dz = self.airframe.drag
        bx = -dx * (r[0] * vx + r[3] * vy + r[6] * vz)
        by = -dy * (r[1] * vx + r[4] * vy + r[7] * vz)
        bz = thrust - dz * (r[2] * vx + r[5] * vy + r[8] * vz)
        f = (
            r[0] * bx + r[1] * by + r[2] * bz,
            r[3] * bx + r[4] * by + r[5] * bz,
            r[6] * bx + r[7] * by + r[8] * bz,
        )
        p.applyExternalForce(b, -1, f, self._pos, p.WORLD_FRAME, physicsClientId=cid)
        torque = (
            r[0] * tx + r[1] * ty + r[2] * tz,
            r[3] * tx + r[4] * ty + r[5] * tz,
            r[6] * tx + r[7] * ty + r[8] * tz,
        )
        p.applyExternalTorque(b, -1, torque, p.WORLD_FRAME, physicsClientId=cid)
        self._membrane_contact(zx, zy, zz)
        p.stepSimulation(physicsClientId=cid)
        self._step_count += 1
        self.t_s = self._step_count * self.dt_s
        self._v_prev = self._vel
        self._read_state()
        if self._constraint is not None:
            fz = p.getConstraintState(self._constraint, physicsClientId=cid)
            r = self._rot
            # Reaction on the vehicle (parent) in world axes, projected on z_body: tension < 0.
            self.contact_force_n = fz[0] * r[2] + fz[1] * r[5] + fz[2] * r[8]
        self.load_cell.update(self.t_s, self.contact_force_n)
        if self._step_count % self._clear_every == 0:
            self._update_clearance()

    def step_for(self, duration_s: float) -> None:
        """Step until ``duration_s`` of vehicle time has passed (rounded to whole steps)."""
        for _ in range(max(0, round(duration_s / self.dt_s))):
            self.step()

    def _control_tick(self) -> None:
        dt_c = self.dt_s * self._control_every
        # Acceleration by finite difference over one physics step, refreshed at the control rate.
        v, v0 = self._vel, self._v_prev
        self._acc = ((v[0] - v0[0]) / self.dt_s, (v[1] - v0[1]) / self.dt_s, (v[2] - v0[2]) / self.dt_s)
        w = self.config.wind
        if w.gust_std_m_s > 0.0:
            a = math.exp(-dt_c / w.gust_tau_s)
            s = w.gust_std_m_s * math.sqrt(1.0 - a * a)
            n = self._rng.normal(0.0, 1.0, 3)
            self._gust = [a * g + s * float(k) for g, k in zip(self._gust, n, strict=True)]
            st = self._wind_steady
            self.wind_m_s = (st[0] + self._gust[0], st[1] + self._gust[1], st[2] + self._gust[2])
        if self._step_count > 0:
            self.gripper.step(dt_c)  # exact discretisation: the control period loses nothing
        cmd = self.flight.update(self.t_s, self._pos, self._vel, self._q_wxyz(), self._rates_flu())
        if cmd is None:
            self.airframe.stop()
        else:
            self.airframe.command(cmd)
        self._update_grasp()
        self._update_collisions()

    # -- gripper ------------------------------------------------------------------------------
    def _membrane_contact(self, zx: float, zy: float, zz: float) -> None:
        """Ray-cast the membrane's penetration, apply F_ug (eq. (1)) + damping + lateral friction."""
        cid = self.client_id
        r = self._rot
        px, py, pz = self._pos
        if not self._surface_possible(px, py, pz, zz):
            self.penetration_m = 0.0
            self._contact_body = None
            if self._constraint is None:
                self.contact_force_n = 0.0
            self._x_prev = 0.0
            self.on_ground = False
            self._touching = False
            return
        top = self._offset_m - self._travel_m
        bottom = self._offset_m + _RAY_EPS_M
        froms, tos = [], []
        for ox, oy in self._ray_xy:
            cx = px + r[0] * ox + r[1] * oy
            cy = py + r[3] * ox + r[4] * oy
            cz = pz + r[6] * ox + r[7] * oy
            froms.append((cx - zx * top, cy - zy * top, cz - zz * top))
            tos.append((cx - zx * bottom, cy - zy * bottom, cz - zz * bottom))
        hits = p.rayTestBatch(froms, tos, physicsClientId=cid)
        best_x, best = -1.0, None
        for h in hits:
            hid = h[0]
            if hid < 0 or hid == self.vehicle_id:
                continue
            if self._constraint is not None and hid == self._payload_id:
                continue  # attached: the payload hangs inside the jammed membrane
            x = self._travel_m - h[2] * self._ray_len
            if x > best_x:
                best_x, best = x, h
        if best is None or not self.gripper.in_contact(best_x):
            self.penetration_m = max(0.0, best_x)
            self._contact_body = None if best is None else best[0]
            if self._constraint is None:
                self.contact_force_n = 0.0
            self._x_prev = self.penetration_m
            self.on_ground = False
            self._touching = False
            return
        x = best_x
        prev_body = self._contact_body
        xdot = (x - self._x_prev) / self.dt_s if prev_body == best[0] else 0.0
        if not self._touching:
            # First touch after being free: record the speed along -z_body for the mission summary.
            v = self._vel
            speed = -(v[0] * zx + v[1] * zy + v[2] * zz)
            if best[0] == self._payload_id and self.first_payload_contact_speed_m_s is None:
                self.first_payload_contact_speed_m_s = speed
            if best[0] in self._static_ids:
                self.last_touchdown_speed_m_s = speed
        self._touching = True
        self._x_prev = x
        self._contact_body = best[0]
        self.penetration_m = x
        fn = self.gripper.force_n(x) + self._damping * xdot
        fn = max(0.0, fn)
        if self._constraint is None:
            self.contact_force_n = fn
        self.on_ground = best[0] in self._static_ids
        # Lateral viscous friction bounded by mu * F_n (the membrane grips what it presses on).
        vx, vy, vz = self._vel
        vn = vx * zx + vy * zy + vz * zz
        lx, ly, lz = vx - vn * zx, vy - vn * zy, vz - vn * zz
        lat = math.sqrt(lx * lx + ly * ly + lz * lz)
        fl = min(self._lat_c * lat, self._mu * fn)
        k = -fl / lat if lat > 1e-9 else 0.0
        fx, fy, fz = zx * fn + k * lx, zy * fn + k * ly, zz * fn + k * lz
        hp = best[3]
        p.applyExternalForce(self.vehicle_id, -1, (fx, fy, fz), hp, p.WORLD_FRAME, physicsClientId=cid)
        if best[0] not in self._static_ids:
            # External forces do not wake a sleeping body (the payload sleeps at rest, see world.py).
            p.changeDynamics(best[0], -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)
            p.applyExternalForce(best[0], -1, (-fx, -fy, -fz), hp, p.WORLD_FRAME, physicsClientId=cid)

    def _surface_possible(self, px: float, py: float, pz: float, zz: float) -> bool:
        """Cheap broadphase: can anything be under the membrane? (Saves the ray batch in free flight.)

        The ground plane is checked analytically; other bodies with a pybullet AABB query around the
        membrane, cached while the vehicle stays within ``_BROADPHASE_MARGIN_M`` of the query point.
        """
        if self._ground and pz - zz * self._offset_m < _BROADPHASE_MARGIN_M:
            return True
        c = self._bp_cache
        reuse = _BP_REUSE_M
        if c is not None and abs(px - c[0]) < reuse and abs(py - c[1]) < reuse and abs(pz - c[2]) < reuse:
            return c[3]
        m = _BROADPHASE_MARGIN_M + self.config.gripper_mount.membrane_radius_m
        lo_z = pz - self._offset_m - _RAY_EPS_M - _BROADPHASE_MARGIN_M
        hi_z = pz - self._offset_m + self._travel_m + _BROADPHASE_MARGIN_M
        found = p.getOverlappingObjects(
            [px - m, py - m, lo_z], [px + m, py + m, hi_z], physicsClientId=self.client_id
        )
        ignore = self._bp_ignore
        if self._constraint is not None and self._payload_id is not None:
            ignore = ignore | {self._payload_id}  # the rays skip an attached payload anyway
        possible = any(b not in ignore for b, _ in found) if found else False
        self._bp_cache = (px, py, pz, possible)
        return possible

    def _update_grasp(self) -> None:
        in_contact = self._contact_body == self._payload_id and self._payload_id is not None
        if self._constraint is not None:
            in_contact = True
        attached = self.grasp.update(
            self.t_s, in_contact, self.contact_force_n, self.gripper.state, self.gripper.close_commanded
        )
        if attached and self._constraint is None and self._payload_id is not None:
            self._attach()
        elif not attached and self._constraint is not None:
            p.removeConstraint(self._constraint, physicsClientId=self.client_id)
            self._constraint = None
            self.contact_force_n = 0.0

    def _attach(self) -> None:
        cid = self.client_id
        p.changeDynamics(self._payload_id, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)
        ppos, porn = p.getBasePositionAndOrientation(self._payload_id, physicsClientId=cid)
        inv_pos, inv_orn = p.invertTransform(self._pos, self._orn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, ppos, porn)
        self._constraint = p.createConstraint(
            self.vehicle_id, -1, self._payload_id, -1, p.JOINT_FIXED, [0.0, 0.0, 0.0],
            rel_pos, [0.0, 0.0, 0.0], parentFrameOrientation=rel_orn, physicsClientId=cid,
        )
        p.changeConstraint(self._constraint, maxForce=1e4, physicsClientId=cid)

    def gripper_command(self, close: bool) -> None:
        """CLOSE (jam, beta -> 0) or OPEN (fluidize, release)."""
        self.gripper.command(close)

    @property
    def payload_attached(self) -> bool:
        return self._constraint is not None

    @property
    def grasp_event(self) -> str | None:
        return self.grasp.last_event

    def payload_pose(self) -> tuple[Vec3, tuple[float, float, float, float]]:
        """Payload centre position (ENU) [m] and orientation (wxyz); raises if there is no payload."""
        if self._payload_id is None:
            msg = "payload_pose: this world has no payload (sim.payload.enabled is false)"
            raise RuntimeError(msg)
        pos, (x, y, z, w) = p.getBasePositionAndOrientation(self._payload_id, physicsClientId=self.client_id)
        return (pos[0], pos[1], pos[2]), (w, x, y, z)

    # -- sensors ------------------------------------------------------------------------------
    def load_cell_n(self) -> float:
        """Latest load-cell sample [N], compression positive, payload weight negative."""
        return self.load_cell.reading_n

    @property
    def load_cell_sample_t_s(self) -> float:
        return self.load_cell.sample_t_s

    def tare(self) -> None:
        """Zero the load cell at its present reading."""
        self.load_cell.tare()

    # -- truth --------------------------------------------------------------------------------
    def _q_wxyz(self) -> tuple[float, float, float, float]:
        x, y, z, w = self._orn
        return (w, x, y, z)

    def _rates_flu(self) -> Vec3:
        r, (ax, ay, az) = self._rot, self._angvel
        return (
            r[0] * ax + r[3] * ay + r[6] * az,
            r[1] * ax + r[4] * ay + r[7] * az,
            r[2] * ax + r[5] * ay + r[8] * az,
        )

    def truth(self) -> Truth:
        """Ground-truth snapshot of the vehicle (see :class:`Truth`)."""
        r, (px, py, pz) = self._rot, self._pos
        o = self._offset_m
        return Truth(
            t_s=self.t_s,
            position_m=(px, py, pz),
            velocity_m_s=tuple(self._vel),  # type: ignore[arg-type]
            q_wxyz=self._q_wxyz(),
            rates_flu_rad_s=self._rates_flu(),
            acceleration_m_s2=self._acc,
            on_ground=self.on_ground,
            landed=self.flight.landed,
            armed=self.flight.armed,
            membrane_bottom_m=(px - r[2] * o, py - r[5] * o, pz - r[8] * o),
        )

    # -- summary: collisions and clearance ------------------------------------------------------
    def _update_collisions(self) -> None:
        if not self._obstacle_ids:
            return
        hit = any(
            c[2] in self._obstacle_ids
            for c in p.getContactPoints(bodyA=self.vehicle_id, physicsClientId=self.client_id)
        )
        if hit:
            # Bounces within the debounce window belong to the same collision.
            if self.t_s - self._last_hit_t_s > self.config.physics.collision_debounce_s:
                self.collisions += 1
            self._last_hit_t_s = self.t_s

    def _update_clearance(self) -> None:
        if not self._obstacle_ids:
            return
        cid, rng = self.client_id, self.config.physics.clearance_range_m
        px, py, pz = self._pos
        cand = p.getOverlappingObjects(
            [px - rng, py - rng, pz - rng], [px + rng, py + rng, pz + rng], physicsClientId=cid
        )
        nearest = math.inf
        for body, _link in cand or ():
            if body in self._obstacle_ids:
                for pt in p.getClosestPoints(self.vehicle_id, body, rng, physicsClientId=cid):
                    nearest = min(nearest, max(0.0, pt[8]))
        self.clearance_m = nearest
        self.min_clearance_m = min(self.min_clearance_m, nearest)

    # -- camera hook --------------------------------------------------------------------------
    def camera_pose(self, spec: Any = None) -> tuple[Any, Any]:
        """(camera position ENU [m], R_world_cam) for the camera mount in ``spec`` (or the config's)."""
        from hil_sim.camera import camera_pose_world

        return camera_pose_world(self._pos, self._q_wxyz(), spec if spec is not None else self.config.camera)

    def render_camera(self, spec: Any = None, t_us: int | None = None) -> Any:
        """Render one RGB-D frame from the vehicle's camera (hil_sim.camera.CameraRenderer)."""
        from hil_sim.camera import CameraRenderer

        spec = spec if spec is not None else self.config.camera
        if self._camera is None or self._camera[0] != spec:
            self._camera = (spec, CameraRenderer(self.client_id, spec, seed=self.seed))
        pos, r_wc = self.camera_pose(spec)
        t = t_us if t_us is not None else round(self.t_s * 1e6)
        return self._camera[1].render(pos, r_wc, t)

    # -- lifetime -----------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if not self._closed:
            self._closed = True
            if self.egl_loaded:
                from hil_sim.camera import unload_egl_plugin

                unload_egl_plugin(self.client_id)
            try:
                p.disconnect(physicsClientId=self.client_id)
            except p.error:
                pass

    def __del__(self) -> None:
        self.close()

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
