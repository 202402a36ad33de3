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

Parts
-----
``Simulation`` owns the pybullet client, the vehicle body and the step: airframe thrust and torques,
drag on the air-relative velocity, wind gusts, and the flight stack at the control rate. The
membrane's contact force and the grasp constraint (eqs. (1)-(3)) are :mod:`hil_sim.physics.membrane`;
collisions and clearance (truth for the summary) are :mod:`hil_sim.physics.obstacle_metrics`; the scenery
is :mod:`hil_sim.physics.world`; the load cell is :mod:`hil_sim.physics.sensors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p

from aerocommon.types import Vec3
from hil_sim.config.sim import SimConfig
from hil_sim.physics.airframe import Airframe
from hil_sim.physics.gripper import GraspLogic, UgGripper
from hil_sim.physics.membrane import MembraneContact, equilibrium_penetration
from hil_sim.physics.obstacle_metrics import ObstacleMetrics
from hil_sim.physics.sensors import LoadCell
from hil_sim.physics.world import World
from hil_sim.px4.flight_stack import FlightStack

__all__ = ["Simulation", "Truth"]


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
        # The EGL renderer plugin must be loaded before any body exists (hil_sim.physics.camera); ~0.7 s.
        if egl is None:
            egl = cfg.camera.renderer != "tiny"
        if egl:
            from hil_sim.physics.camera import load_egl_plugin

            self.egl_loaded = load_egl_plugin(cid)
        p.setGravity(0.0, 0.0, -ph.gravity_m_s2, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt_s, numSolverIterations=ph.solver_iterations, physicsClientId=cid
        )
        self.world = World.build(cid, cfg)
        self._payload_id = self.world.payload_id

        # Models.
        self.gripper = UgGripper(cfg.gripper)
        self.grasp = GraspLogic(cfg.gripper)
        self.airframe = Airframe(cfg.vehicle, self.dt_s)
        self.flight = FlightStack(cfg.vehicle, cfg.flight_stack, ph.gravity_m_s2)
        self.load_cell = LoadCell(cfg.load_cell, self._rng)
        self._offset_m = cfg.gripper_mount.membrane_offset_m
        self._travel_m = cfg.gripper.travel_m

        self.vehicle_id = self._make_vehicle()
        self.membrane = MembraneContact(cid, self.vehicle_id, self.world, cfg, self.gripper, self.grasp, self.dt_s)
        self.obstacles = ObstacleMetrics(cid, self.vehicle_id, self.world.obstacle_ids, ph)
        # Wind (Gauss-Markov gusts, updated at the control rate).
        self._wind_steady = cfg.wind.steady_m_s
        self._gust = [0.0, 0.0, 0.0]
        self.wind_m_s: Vec3 = tuple(cfg.wind.steady_m_s)  # type: ignore[assignment]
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
        x_eq = equilibrium_penetration(self.gripper, self._travel_m, v.mass_kg * self.config.physics.gravity_m_s2)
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
        self.membrane.apply(self._pos, r, self._vel)
        p.stepSimulation(physicsClientId=cid)
        self._step_count += 1
        self.t_s = self._step_count * self.dt_s
        self._v_prev = self._vel
        self._read_state()
        self.membrane.read_constraint(self._rot)
        self.load_cell.update(self.t_s, self.membrane.contact_force_n)
        if self._step_count % self._clear_every == 0:
            self.obstacles.update_clearance(self._pos)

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
        self.membrane.update_grasp(self.t_s, self._pos, self._orn)
        self.obstacles.update_collisions(self.t_s)

    # -- gripper ------------------------------------------------------------------------------
    def gripper_command(self, close: bool) -> None:
        """CLOSE (jam, beta -> 0) or OPEN (fluidize, release)."""
        self.gripper.command(close)

    @property
    def payload_attached(self) -> bool:
        return self.membrane.constraint is not None

    @property
    def grasp_event(self) -> str | None:
        return self.grasp.last_event

    @property
    def contact_force_n(self) -> float:
        """Membrane force this step [N] (the constraint's reaction while attached); no noise."""
        return self.membrane.contact_force_n

    @property
    def penetration_m(self) -> float:
        """Open-membrane penetration x of eq. (1) [m] (0 without contact)."""
        return self.membrane.penetration_m

    @property
    def on_ground(self) -> bool:
        """The membrane touches the ground or an obstacle."""
        return self.membrane.on_ground

    @property
    def first_payload_contact_speed_m_s(self) -> float | None:
        return self.membrane.first_payload_contact_speed_m_s

    @property
    def last_touchdown_speed_m_s(self) -> float | None:
        return self.membrane.last_touchdown_speed_m_s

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
            velocity_m_s=tuple(self._vel),
            q_wxyz=self._q_wxyz(),
            rates_flu_rad_s=self._rates_flu(),
            acceleration_m_s2=self._acc,
            on_ground=self.on_ground,
            landed=self.flight.landed,
            armed=self.flight.armed,
            membrane_bottom_m=(px - r[2] * o, py - r[5] * o, pz - r[8] * o),
        )

    # -- summary: collisions and clearance ------------------------------------------------------
    @property
    def collisions(self) -> int:
        return self.obstacles.collisions

    @property
    def min_clearance_m(self) -> float:
        return self.obstacles.min_clearance_m

    @property
    def clearance_m(self) -> float:
        return self.obstacles.clearance_m

    # -- camera hook --------------------------------------------------------------------------
    def camera_pose(self, spec: Any = None) -> tuple[Any, Any]:
        """(camera position ENU [m], R_world_cam) for the camera mount in ``spec`` (or the config's)."""
        from hil_sim.physics.camera import camera_pose_world

        return camera_pose_world(self._pos, self._q_wxyz(), spec if spec is not None else self.config.camera)

    def render_camera(self, spec: Any = None, t_us: int | None = None) -> Any:
        """Render one RGB-D frame from the vehicle's camera (hil_sim.physics.camera.CameraRenderer)."""
        from hil_sim.physics.camera import CameraRenderer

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
                from hil_sim.physics.camera import unload_egl_plugin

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
