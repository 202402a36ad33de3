"""Typed models of a mission file's ``sim:`` section (world, payload, vehicle, physics, sensors, faults).

All models are frozen pydantic v2 models that reject unknown keys; every field states its unit and
default. Frames: world ENU (x east, y north, z up, metres), body FLU, yaw from +x counter-clockwise.
A mission file's ``sim:`` section is validated with :class:`SimConfig` (the simulator knows nothing
of the rest of the mission file); ``SimConfig()`` alone is a valid, empty-world configuration with the
authors' hexacopter (``shared/reference/ug-model-facts.md``). The gripper's coefficients are
:mod:`hil_sim.config.gripper`, the realism presets :mod:`hil_sim.config.realism`; this package imports
nothing else of the simulator.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.camera.config import CameraConfig
from aerocommon.types import Vec3
from hil_sim.config.gripper import UgParams
from hil_sim.config.realism import RealismConfig

__all__ = [
    "Rgba",
    "BoxObstacle",
    "CylinderObstacle",
    "Obstacle",
    "GroundConfig",
    "WorldConfig",
    "PayloadConfig",
    "DropoffConfig",
    "VehicleParams",
    "GripperMountConfig",
    "FlightStackParams",
    "PhysicsConfig",
    "LoadCellConfig",
    "WindConfig",
    "FaultsConfig",
    "CompanionClockConfig",
    "SimConfig",
]

Rgba = tuple[float, float, float, float]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


def _check_rgba(rgba: Rgba, what: str) -> None:
    if any(not 0.0 <= c <= 1.0 for c in rgba):
        msg = f"{what}: every RGBA component must be in [0, 1] (got {rgba})"
        raise ValueError(msg)


class BoxObstacle(BaseModel):
    """A static box (wall, car body, pillar with a square section)."""

    model_config = _FROZEN
    shape: Literal["box"] = "box"
    name: str = Field("box", description="label used in logs and the mission summary; default 'box'")
    position_m: Vec3 = Field(..., description="ENU centre of the box [m]; required")
    size_m: Vec3 = Field(..., description="full edge lengths along the box's own x, y, z [m]; required")
    yaw_rad: float = Field(0.0, description="rotation about world z, CCW from +x [rad]; default 0")
    color_rgba: Rgba = Field((0.6, 0.6, 0.6, 1.0), description="RGBA in [0, 1]; default grey")

    @model_validator(mode="after")
    def _check(self) -> BoxObstacle:
        if any(s <= 0.0 for s in self.size_m):
            msg = f"box '{self.name}': size_m must be > 0 on every axis (got {self.size_m})"
            raise ValueError(msg)
        _check_rgba(self.color_rgba, f"box '{self.name}'")
        return self


class CylinderObstacle(BaseModel):
    """A static upright cylinder (round pillar, bollard)."""

    model_config = _FROZEN
    shape: Literal["cylinder"] = "cylinder"
    name: str = Field("cylinder", description="label used in logs and the summary; default 'cylinder'")
    position_m: Vec3 = Field(..., description="ENU centre of the cylinder [m]; required")
    radius_m: float = Field(..., gt=0.0, description="radius [m]; required, > 0")
    height_m: float = Field(..., gt=0.0, description="height along world z [m]; required, > 0")
    color_rgba: Rgba = Field((0.6, 0.6, 0.6, 1.0), description="RGBA in [0, 1]; default grey")

    @model_validator(mode="after")
    def _check(self) -> CylinderObstacle:
        _check_rgba(self.color_rgba, f"cylinder '{self.name}'")
        return self


Obstacle = Annotated[BoxObstacle | CylinderObstacle, Field(discriminator="shape")]


class GroundConfig(BaseModel):
    """The ground plane z = 0."""

    model_config = _FROZEN
    enabled: bool = Field(True, description="add the plane z = 0; default true")
    color_rgba: Rgba = Field((0.35, 0.35, 0.38, 1.0), description="RGBA in [0, 1]; default dark grey")
    lateral_friction: float = Field(1.0, ge=0.0, description="Coulomb friction coefficient [-]; default 1")


class WorldConfig(BaseModel):
    """Static scenery: the ground and obstacles (walls, pillars, cars as boxes and cylinders)."""

    model_config = _FROZEN
    ground: GroundConfig = Field(default_factory=GroundConfig, description="ground plane; default on")
    obstacles: tuple[Obstacle, ...] = Field((), description="static boxes/cylinders; default none")


class PayloadConfig(BaseModel):
    """The object to pick up: an upright cylinder standing on the ground (its TRUE pose)."""

    model_config = _FROZEN
    enabled: bool = Field(True, description="spawn the payload; default true")
    position_m: Vec3 = Field(
        (0.0, -2.5, 0.0),
        description="ENU position of the centre of the payload's BOTTOM face [m]; default (0, -2.5, 0)",
    )
    diameter_m: float = Field(0.06, gt=0.0, description="cylinder diameter [m]; default 0.06")
    height_m: float = Field(0.06, gt=0.0, description="cylinder height [m]; default 0.06")
    mass_kg: float = Field(0.2, gt=0.0, description="mass [kg]; default 0.2 (the paper's payload)")
    color_rgba: Rgba = Field((0.1, 0.8, 0.1, 1.0), description="RGBA in [0, 1]; default green")
    lateral_friction: float = Field(1.0, ge=0.0, description="friction coefficient [-]; default 1")
    rolling_resistance: float = Field(
        0.01, ge=0.0, le=1.0,
        description="rolling resistance coefficient c_rr of the cylinder on its side [-] (Bullet's rolling "
        "friction = c_rr x radius); default 0.01 (a can on concrete); 0: a tipped payload rolls for ever")

    @model_validator(mode="after")
    def _check(self) -> PayloadConfig:
        _check_rgba(self.color_rgba, "payload")
        return self


class DropoffConfig(BaseModel):
    """The drop-off marker: a thin visual disk on the ground (no collision)."""

    model_config = _FROZEN
    enabled: bool = Field(True, description="draw the marker; default true")
    position_m: Vec3 = Field((0.0, 8.0, 0.0), description="ENU centre of the marker [m]; default (0, 8, 0)")
    radius_m: float = Field(0.5, gt=0.0, description="marker radius [m]; default 0.5")
    color_rgba: Rgba = Field((0.9, 0.2, 0.2, 1.0), description="RGBA in [0, 1]; default red")


class VehicleParams(BaseModel):
    """Hexacopter rigid body and propulsion (defaults: the authors' firefly_ug, ug-model-facts §7).

    Rotors sit on a circle of ``arm_length_m`` at 60 deg spacing starting at the body +x axis, with
    alternating spin; each rotor's thrust is ``k_thrust * w**2`` and its drag torque
    ``k_moment * thrust`` about the rotor axis, with a first-order lag on the rotor speed.
    """

    model_config = _FROZEN
    mass_kg: float = Field(1.84, gt=0.0, description="total mass incl. gripper and camera [kg]; default 1.84")
    inertia_kg_m2: Vec3 = Field(
        (0.0347563, 0.0458929, 0.0977), description="principal inertia Ixx, Iyy, Izz, body FLU [kg m^2]"
    )
    arm_length_m: float = Field(
        0.215, gt=0.0, description="rotor distance from the centre [m]; default 0.215"
    )
    rotor_count: Literal[6] = Field(6, description="number of rotors (hexacopter only); default 6")
    k_thrust_n_s2: float = Field(8.54858e-6, gt=0.0, description="thrust constant [N/(rad/s)^2]")
    k_moment_m: float = Field(0.016, gt=0.0, description="drag torque / thrust per rotor [m]; default 0.016")
    max_rotor_speed_rad_s: float = Field(838.0, gt=0.0, description="rotor speed limit [rad/s]; default 838")
    motor_tau_up_s: float = Field(
        0.0125, gt=0.0, description="motor lag when speeding up [s]; default 0.0125"
    )
    motor_tau_down_s: float = Field(0.025, gt=0.0, description="motor lag when slowing [s]; default 0.025")
    idle_thrust_fraction: float = Field(
        0.05, ge=0.0, lt=0.5, description="per-rotor thrust armed at idle, fraction of max [-]; default 0.05"
    )
    linear_drag_n_s_m: Vec3 = Field(
        (0.25, 0.25, 0.35), description="linear drag on air-relative velocity, body FLU [N s/m]"
    )
    hull_radius_m: float = Field(
        0.315, gt=0.0, description="collision hull radius incl. props [m]; default 0.315"
    )
    hull_height_m: float = Field(0.08, gt=0.0, description="collision hull height [m]; default 0.08")
    start_position_m: Vec3 = Field(
        (0.0, 0.0, 0.0), description="ENU point the vehicle stands on at start (below its membrane) [m]; default 0"
    )
    start_yaw_rad: float = Field(0.0, description="initial yaw, ENU [rad]; default 0")

    @property
    def max_total_thrust_n(self) -> float:
        """Collective thrust with every rotor at full speed [N]."""
        return self.rotor_count * self.k_thrust_n_s2 * self.max_rotor_speed_rad_s**2

    @model_validator(mode="after")
    def _check(self) -> VehicleParams:
        if any(i <= 0.0 for i in self.inertia_kg_m2):
            msg = f"vehicle: inertia_kg_m2 must be > 0 on every axis (got {self.inertia_kg_m2})"
            raise ValueError(msg)
        return self  # the thrust-to-weight check needs the world's gravity: SimConfig._check


class GripperMountConfig(BaseModel):
    """Where the jamming gripper sits under the body (geometry from ug-model-facts §3, §6)."""

    model_config = _FROZEN
    membrane_offset_m: float = Field(
        0.109, gt=0.0, description="body origin to the open membrane's lowest point, -z_body [m]; default 0.109"
    )
    membrane_radius_m: float = Field(0.0375, gt=0.0, description="membrane radius [m]; default 0.0375")
    damping_n_s_m: float = Field(
        40.0, ge=0.0, description="compression-only damping of the membrane contact [N s/m]; default 40"
    )
    friction_coefficient: float = Field(
        1.0, ge=0.0, description="membrane-surface lateral friction limit [-]; default 1"
    )
    lateral_damping_n_s_m: float = Field(
        30.0, ge=0.0, description="viscous lateral contact force below the friction limit [N s/m]; default 30"
    )
    lateral_stiffness_n_m: float = Field(
        300.0, ge=0.0, description="stiction: shear stiffness of the membrane on what it presses, below the friction "
        "limit [N/m]; default 300 (of the order of the open membrane's normal stiffness); 0: viscous friction only"
    )


class FlightStackParams(BaseModel):
    """Gains and limits of the PX4-like cascade (nearest PX4 parameter in brackets).

    Tuned so the closed-loop velocity step responses are close to first order with the paper's
    Table 1 lags (x, y 0.51 s; z 0.40 s; yaw rate 0.54 s); measured values are in docs/deviations.md.
    """

    model_config = _FROZEN
    pos_p_xy: float = Field(0.95, gt=0.0, description="position P, xy [1/s] (MPC_XY_P); default 0.95")
    pos_p_z: float = Field(1.0, gt=0.0, description="position P, z [1/s] (MPC_Z_P); default 1.0")
    vel_p_xy: float = Field(1.5, gt=0.0, description="velocity P, xy [1/s] (MPC_XY_VEL_P_ACC); default 1.5")
    vel_i_xy: float = Field(0.3, ge=0.0, description="velocity I, xy [1/s^2] (MPC_XY_VEL_I_ACC); default 0.3")
    vel_p_z: float = Field(2.3, gt=0.0, description="velocity P, z [1/s] (MPC_Z_VEL_P_ACC); default 2.3")
    vel_i_z: float = Field(0.8, ge=0.0, description="velocity I, z [1/s^2] (MPC_Z_VEL_I_ACC); default 0.8")
    vel_i_limit_m_s2: float = Field(4.0, gt=0.0, description="integrator clamp per axis [m/s^2]; default 4")
    att_p_rp: float = Field(6.5, gt=0.0, description="attitude P roll/pitch [1/s] (MC_ROLL_P); default 6.5")
    att_p_yaw: float = Field(1.52, gt=0.0, description="attitude P yaw [1/s] (MC_YAW_P); default 1.52")
    rate_p: Vec3 = Field((18.0, 18.0, 8.0), description="rate P roll, pitch, yaw [1/s] (MC_*RATE_P)")
    rate_i: Vec3 = Field((2.0, 2.0, 1.0), description="rate I roll, pitch, yaw [1/s^2] (MC_*RATE_I)")
    max_rate_rad_s: Vec3 = Field((3.8, 3.8, 3.5), description="body-rate limits [rad/s] (MC_*RATE_MAX)")
    max_vel_xy_m_s: float = Field(5.0, gt=0.0, description="horizontal speed limit [m/s] (MPC_XY_VEL_MAX)")
    max_vel_up_m_s: float = Field(3.0, gt=0.0, description="climb speed limit [m/s] (MPC_Z_VEL_MAX_UP)")
    max_vel_down_m_s: float = Field(1.5, gt=0.0, description="descent speed limit [m/s] (MPC_Z_VEL_MAX_DN)")
    tilt_max_rad: float = Field(
        0.61, gt=0.0, lt=1.5, description="tilt limit [rad] (MPC_TILTMAX_AIR); 35 deg"
    )
    thrust_min: float = Field(
        0.08, ge=0.0, lt=1.0, description="min collective thrust, normalised (MPC_THR_MIN)"
    )
    thrust_max: float = Field(
        1.0, gt=0.0, le=1.0, description="max collective thrust, normalised (MPC_THR_MAX)"
    )
    hover_thrust: float | None = Field(
        None, gt=0.0, lt=1.0, description="normalised hover thrust (MPC_THR_HOVER); default: the true value"
    )
    land_vz_max_m_s: float = Field(
        0.25, gt=0.0, description="land detector speed limit [m/s] (LNDMC_Z_VEL_MAX)"
    )
    land_low_thrust_fraction: float = Field(
        0.3, gt=0.0, lt=1.0, description="landed needs thrust below this fraction of hover [-]; default 0.3"
    )
    land_trigger_time_s: float = Field(
        0.5, gt=0.0, description="each land-detector stage lasts [s]; default 0.5"
    )


class PhysicsConfig(BaseModel):
    """Fixed-step physics and controller rates."""

    model_config = _FROZEN
    physics_hz: int = Field(500, ge=500, description="pybullet fixed step rate [Hz]; default 500, >= 500")
    control_hz: int = Field(250, gt=0, description="flight-stack rate [Hz]; default 250; divides physics_hz")
    gravity_m_s2: float = Field(9.81, gt=0.0, description="gravity magnitude [m/s^2]; default 9.81")
    solver_iterations: int = Field(20, gt=0, description="pybullet constraint solver iterations; default 20")
    clearance_hz: float = Field(20.0, gt=0.0, description="rate of the min-clearance check [Hz]; default 20")
    collision_debounce_s: float = Field(
        0.5, ge=0.0, description="contacts closer in time than this count as one collision [s]; default 0.5"
    )
    clearance_range_m: float = Field(
        5.0, gt=0.0, description="obstacles farther than this are not measured [m]; default 5"
    )

    @model_validator(mode="after")
    def _check(self) -> PhysicsConfig:
        if self.physics_hz % self.control_hz != 0:
            msg = (
                f"physics: physics_hz must be a multiple of control_hz "
                f"(got physics_hz={self.physics_hz}, control_hz={self.control_hz})"
            )
            raise ValueError(msg)
        return self


class LoadCellConfig(BaseModel):
    """Load cell between membrane and body: compression positive, payload weight negative."""

    model_config = _FROZEN
    rate_hz: float = Field(100.0, gt=0.0, description="sample rate [Hz]; default 100")
    noise_std_n: float = Field(0.02, ge=0.0, description="white noise standard deviation [N]; default 0.02")
    bias_n: float = Field(0.0, description="constant offset until tared [N]; default 0")


class WindConfig(BaseModel):
    """Wind: steady ENU vector plus gusts (first-order Gauss-Markov per axis)."""

    model_config = _FROZEN
    steady_m_s: Vec3 = Field((0.0, 0.0, 0.0), description="mean wind velocity, ENU [m/s]; default calm")
    gust_std_m_s: float = Field(0.0, ge=0.0, description="gust standard deviation per axis [m/s]; default 0")
    gust_tau_s: float = Field(2.0, gt=0.0, description="gust correlation time [s]; default 2")


class FaultsConfig(BaseModel):
    """Link and sensor faults injected per run (link and camera: ``hil_sim.server.faults``; wind and load cell: physics)."""

    model_config = _FROZEN
    uplink_loss: float = Field(
        0.0, ge=0.0, le=1.0, description="GCS->vehicle packet loss probability; default 0"
    )
    downlink_loss: float = Field(0.0, ge=0.0, le=1.0, description="vehicle->GCS loss probability; default 0")
    uplink_latency_s: float = Field(0.0, ge=0.0, description="added GCS->vehicle latency [s]; default 0")
    downlink_latency_s: float = Field(0.0, ge=0.0, description="added vehicle->GCS latency [s]; default 0")
    link_drop_start_s: float | None = Field(
        None, ge=0.0, description="vehicle time the link goes silent both ways [s]; default none"
    )
    link_drop_duration_s: float = Field(0.0, ge=0.0, description="length of that silence [s]; default 0")
    camera_dropout: float = Field(
        0.0, ge=0.0, le=1.0, description="probability a camera frame is lost; default 0"
    )


class CompanionClockConfig(BaseModel):
    """The simulated companion computer's clock relative to vehicle time (``hil_sim.px4.timesync``)."""

    model_config = _FROZEN
    offset_s: float = Field(0.0, ge=0.0, le=1e6, description="Companion time at vehicle time 0 [s]. Default 0.")
    drift_ppm: float = Field(0.0, ge=-1e4, le=1e4, description="Companion clock rate error [ppm]. Default 0.")


class SimConfig(BaseModel):
    """The whole ``sim:`` section of a mission file."""

    model_config = _FROZEN
    world: WorldConfig = Field(default_factory=WorldConfig, description="ground and obstacles")
    payload: PayloadConfig = Field(
        default_factory=PayloadConfig, description="the object's true pose and properties"
    )
    dropoff: DropoffConfig = Field(default_factory=DropoffConfig, description="drop-off marker")
    vehicle: VehicleParams = Field(default_factory=VehicleParams, description="hexacopter parameters")
    flight_stack: FlightStackParams = Field(default_factory=FlightStackParams, description="cascade gains")
    gripper_mount: GripperMountConfig = Field(
        default_factory=GripperMountConfig, description="gripper geometry"
    )
    gripper: UgParams = Field(
        default_factory=UgParams, description="UG model (1)-(3) coefficients and grasp rules"
    )
    camera: CameraConfig = Field(
        default_factory=CameraConfig, description="RGB-D camera mount, size and rate"
    )
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig, description="rates and solver")
    load_cell: LoadCellConfig = Field(default_factory=LoadCellConfig, description="load cell noise and bias")
    wind: WindConfig = Field(default_factory=WindConfig, description="wind")
    faults: FaultsConfig = Field(default_factory=FaultsConfig, description="link/sensor faults")
    companion_clock: CompanionClockConfig = Field(
        default_factory=CompanionClockConfig, description="camera/companion clock offset and drift (TIMESYNC tests)"
    )
    realism: RealismConfig = Field(
        default_factory=RealismConfig, description="PX4-on-a-real-vehicle behaviour (hil_sim.config.realism); default preset px4"
    )
    gripper_served_by: Literal["component", "autopilot", "none"] = Field(
        "component", description="who speaks for the gripper: 'component' (its own MAVLink component 158, as a real "
        "vehicle), 'autopilot' (the old topology: the autopilot serves the dialect), 'none' (a stock PX4 without "
        "gripper); default component")

    @model_validator(mode="after")
    def _check(self) -> SimConfig:
        v = self.vehicle
        z0 = v.start_position_m[2]
        if not math.isfinite(z0) or z0 < 0.0:
            msg = f"vehicle: start_position_m z must be >= 0 (got {z0})"
            raise ValueError(msg)
        weight_n = v.mass_kg * self.physics.gravity_m_s2
        if v.max_total_thrust_n < 1.2 * weight_n:
            msg = (
                f"vehicle: max thrust {v.max_total_thrust_n:.1f} N must be >= 1.2 x weight "
                f"{weight_n:.1f} N (raise max_rotor_speed_rad_s or k_thrust_n_s2)"
            )
            raise ValueError(msg)
        return self
