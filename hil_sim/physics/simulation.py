"""The simulated vehicle in its world: pybullet physics + airframe + jamming gripper, stepping an injected controller.

Public API (hil_sim's autopilot, the tests and the benchmarks code against it)
-----------------------------------------------------------------------------
``sim = Simulation(sim_config, seed=0, *, controller=..., egl=None)`` builds a pybullet DIRECT world
around ``controller``, a :class:`Controller` (what turns the vehicle state into rotor thrusts at the
control rate; PX4's flight stack, built by :func:`hil_sim.px4.vehicle.px4_simulation`). ``egl`` loads
pybullet's EGL renderer plugin first (default: unless ``sim_config.camera.renderer == "tiny"``; costs
~0.7 s; pass ``egl=False`` when no camera is rendered).

* ``sim.step() -> None``            one physics step (``sim.dt_s`` = 1 / physics_hz); the controller
                                     runs every ``physics_hz / control_hz`` steps.
* ``sim.step_for(duration_s)``      steps until ``t_s`` has advanced by ``duration_s``.
* ``sim.t_s: float``                vehicle time [s] since start (0 at construction); ``sim.step_count``.
* ``sim.truth() -> Truth``          frozen snapshot: ``t_s``, ``position_m`` (ENU, body origin),
                                     ``velocity_m_s`` (ENU), ``q_wxyz`` (world ENU <- body FLU),
                                     ``rates_flu_rad_s``, ``acceleration_m_s2`` (ENU dv/dt; gravity not
                                     included: specific force = a - g), ``on_ground`` (touching ground/obstacle),
                                     ``landed`` and ``armed`` (the controller's), ``membrane_bottom_m``
                                     (ENU, open membrane's lowest point).
* ``sim.flight``                    the injected controller, with its own type (``Simulation[FlightStack]``).
* ``sim.gripper: UgGripper``        model state: ``beta``, ``state``, ``close_commanded``.
* ``sim.gripper_command(close: bool)``  CLOSE (jam) / OPEN (release).
* ``sim.load_cell_n() -> float``    latest 100 Hz load-cell sample [N], compression positive.
* ``sim.load_cell_sample_t_s``      vehicle time of that sample [s]; ``sim.tare()`` zeroes it.
* ``sim.contact_force_n``           true membrane force this step [N] (no noise; for logs/tests).
* ``sim.penetration_m``             open-membrane penetration x of eq. (1) [m] (0 without contact).
* ``sim.payload_attached: bool``;  ``sim.payload_pose() -> (position_m ENU of its centre, q_wxyz)``.
* ``sim.collisions: int``           count of new vehicle-obstacle contacts (ground/payload excluded).
* ``sim.min_clearance_m: float``    min hull-to-obstacle distance so far (inf if none within range);
                                     ``sim.clearance_m`` the latest one (``physics.clearance_hz``, within
                                     ``physics.clearance_range_m``).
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
drag on the air-relative velocity, and the controller at the control rate. The
membrane's contact force and the grasp constraint (eqs. (1)-(3)) are :mod:`hil_sim.physics.membrane`;
collisions and clearance (truth for the summary) are :mod:`hil_sim.physics.obstacle_metrics`; the scenery
and the vehicle's body are :mod:`hil_sim.physics.world`; the load cell is :mod:`hil_sim.physics.sensors`,
the wind :mod:`hil_sim.physics.wind`. This package imports
only ``hil_sim.config`` (and aerocommon): it knows no autopilot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from aerocommon.camera.config import CameraConfig
from aerocommon.types import Vec3
from hil_sim.config.sim import SimConfig
from hil_sim.physics.airframe import Airframe
from hil_sim.physics.bullet import c_output_to_log, p
from hil_sim.physics.gripper import GraspLogic, UgGripper
from hil_sim.physics.membrane import MembraneContact, equilibrium_penetration
from hil_sim.physics.obstacle_metrics import ObstacleMetrics
from hil_sim.physics.sensors import LoadCell
from hil_sim.physics.wind import Wind
from hil_sim.physics.world import World, vehicle_body

if TYPE_CHECKING:
    from aerocommon.camera.wire import CameraFrame
    from hil_sim.physics.camera import CameraRenderer

__all__ = ["Controller", "Quat", "Simulation", "Truth"]

Quat = tuple[float, float, float, float]


class Controller(Protocol):
    """What the physics steps at the control rate: vehicle state in, per-rotor thrusts out.

    ``update`` gets vehicle time and the true state (world ENU, body FLU, quaternion wxyz) and returns
    the per-rotor thrust commands [N], or None for motors off. ``armed`` and ``landed`` are read into
    :class:`Truth` (a real vehicle's land detector is its controller's).
    """

    @property
    def armed(self) -> bool: ...

    @property
    def landed(self) -> bool: ...

    def update(
        self, t_s: float, pos_m: Vec3, vel_m_s: Vec3, q_wxyz: Quat, rates_flu_rad_s: Vec3
    ) -> Sequence[float] | None: ...


C_co = TypeVar("C_co", bound=Controller, covariant=True)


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


class Simulation(Generic[C_co]):
    """See the module docstring for the API."""

    def __init__(
        self, sim_config: SimConfig | None = None, seed: int = 0, *, controller: C_co, egl: bool | None = None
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
        self._flight = controller
        self.load_cell = LoadCell(cfg.load_cell, self._rng)
        self._offset_m = cfg.gripper_mount.membrane_offset_m
        self._travel_m = cfg.gripper.travel_m

        # Start resting on the membrane at the static equilibrium (no bounce on the first step).
        x_eq = equilibrium_penetration(self.gripper, self._travel_m, cfg.vehicle.mass_kg * ph.gravity_m_s2)
        self.vehicle_id = vehicle_body(cid, cfg, x_eq)
        self.membrane = MembraneContact(cid, self.vehicle_id, self.world, cfg, self.gripper, self.grasp, self.dt_s)
        self.obstacles = ObstacleMetrics(cid, self.vehicle_id, self.world.obstacle_ids, ph)
        self.wind = Wind(cfg.wind, self._rng)
        self._acc: Vec3 = (0.0, 0.0, 0.0)
        self._v_prev: Vec3 = (0.0, 0.0, 0.0)
        self._camera: tuple[CameraConfig, CameraRenderer] | None = None
        self._read_state()

    @property
    def step_count(self) -> int:
        """Physics steps taken so far (``t_s = step_count * dt_s``)."""
        return self._step_count

    @property
    def flight(self) -> C_co:
        """The injected controller (PX4's flight stack in :func:`hil_sim.px4.vehicle.px4_simulation`)."""
        return self._flight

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
        wx, wy, wz = self.wind.velocity_m_s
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
        self.wind.step(dt_c)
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
    def camera_pose(self, spec: CameraConfig | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(camera position ENU [m], R_world_cam) for the camera mount in ``spec`` (or the config's)."""
        from hil_sim.physics.camera import camera_pose_world

        return camera_pose_world(self._pos, self._q_wxyz(), spec if spec is not None else self.config.camera)

    def render_camera(self, spec: CameraConfig | None = None, t_us: int | None = None) -> CameraFrame:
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
                with c_output_to_log("pybullet disconnect"):  # the EGL plugin says goodbye on fd 1
                    p.disconnect(physicsClientId=self.client_id)
            except p.error:
                pass

    def __del__(self) -> None:
        self.close()

    def __enter__(self) -> Simulation[C_co]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
