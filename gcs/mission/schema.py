"""The mission file: one typed loader (pydantic v2) for `missions/*.yaml`.

Rules, in the order the loader applies them:
  0. The hostile-input limits (`safe_yaml.py`: size, encoding, depth, aliases, duplicate keys,
     non-finite or huge values), refused by path before any rule below.
  1. The top level is a mapping with `version:`; `version` is checked before any other field, so a
     future format is refused with a clear message.
  2. Every model forbids unknown keys and is frozen; every field documents its unit and default.
  3. Errors name the file, the JSON path of the field, the rule and the bad value, e.g.
     ``missions/x.yaml: $.obstacles[3].semi_axes_m[0]: must be > 0 (got -1.0)``.
  4. Geometry (`geometry.py`): home, the payload estimate and the drop-off centre must not lie inside an
     obstacle inflated by the body radius, and the payload and drop-off must be reachable from home in
     the plane.

Frames: world ENU, metres, yaw in rad from +x counter-clockwise (DESIGN.md). The controller sections
(`mpc`, `force`, `camera`, `blob`, `tracker`) are the other units' config models, composed here (see
`components.py`). The simulator's `sim:` section stays a raw mapping here: the composition root
(`gcs.composition.sim_config`) validates it with the simulator's own model, errors located at `$.sim...`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from aerocommon.types import Vec2, Vec3
from gcs.autopilot import PROFILES
from gcs.control import XyCascadeConfig
from gcs.mission.components import (
    BlobConfig,
    ForceControlConfig,
    MpcConfig,
    TrackerConfig,
)
from gcs.mission.errors import MissionFileError, from_validation_error
from gcs.mission.geometry import inside_any, reachable
from gcs.mission.link_config import Link
from gcs.mission.safe_yaml import check_values, load_yaml_file
from gcs.perception.config import MissionCameraConfig

__all__ = [
    "SUPPORTED_VERSION",
    "Dropoff",
    "Flight",
    "Frame",
    "GeodeticOrigin",
    "Grasp",
    "Home",
    "Mission",
    "Obstacle",
    "Payload",
    "Route",
    "Timeouts",
    "Vehicle",
    "load_mission",
    "parse_mission",
]

SUPPORTED_VERSION = 1

Pos = Annotated[float, Field(gt=0.0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Home(_Model):
    """Start and final landing spot."""

    position_m: Vec3 = Field(description="ENU position of the vehicle's gripper on the ground [m]; required.")
    yaw_rad: float = Field(0.0, description="Heading at start [rad], ENU from +x CCW; default 0.")
    tolerance_m: Pos = Field(0.5, description="With a geodetic frame origin: preflight refuses to fly when the "
                             "vehicle is farther than this from home in xy [m]; default 0.5.")


class GeodeticOrigin(_Model):
    """The mission frame's origin on the globe (WGS84), for `frame.origin`."""

    lat_deg: float = Field(ge=-90.0, le=90.0, description="Latitude [deg]; required.")
    lon_deg: float = Field(ge=-180.0, le=180.0, description="Longitude [deg]; required.")
    alt_m: float = Field(description="Altitude AMSL [m]; required.")


class Frame(_Model):
    """How the mission's ENU frame is anchored to the vehicle's (DESIGN.md, mission frame contract)."""

    origin: Literal["home"] | GeodeticOrigin = Field(
        "home", description="`home`: the vehicle's local position at preflight is `home.position_m`; or "
        "{lat_deg, lon_deg, alt_m}: the mission frame's origin, matched to the autopilot's GPS_GLOBAL_ORIGIN; "
        "default home.")


class Obstacle(_Model):
    """An area the MPC must not enter: an axis-aligned ellipse in xy (paper eq. (28)), never overflown."""

    name: str = Field("", description="Label for logs and plots; default ''.")
    center_m: Vec2 = Field(description="Centre (o_x, o_y) in world ENU [m]; required.")
    semi_axes_m: tuple[Pos, Pos] = Field(description="Semi-axes (o_sx/2, o_sy/2) along x and y [m], > 0.")


class Payload(_Model):
    """What the operator knows about the payload (the simulator's truth is in `sim:`)."""

    position_m: Vec3 = Field(description="Estimated centre of the payload's top face, ENU [m]; required.")
    uncertainty_m: float = Field(0.5, ge=0.0, description="Radius of the estimate's uncertainty [m]; 0.5.")
    shape: Literal["cylinder", "box", "sphere"] = Field("cylinder", description="Rough shape; 'cylinder'.")
    size_m: tuple[Pos, Pos] = Field((0.08, 0.10), description="(diameter or width, height) [m]; (0.08, 0.1).")
    mass_kg: float = Field(0.2, gt=0.0, description="Expected mass [kg], for the grasp check; 0.2.")
    color: Literal["green", "red", "blue", "yellow"] = Field("green", description="Blob colour; 'green'.")


class Dropoff(_Model):
    """Where the payload is to be put down."""

    center_m: Vec2 = Field(description="Centre of the drop-off area, ENU xy [m]; required.")
    radius_m: Pos = Field(0.5, description="Radius of the area [m]; 0.5.")
    ground_z_m: float = Field(0.0, description="Ground height of the area [m]; 0.")


class Route(_Model):
    """Optional via points per leg, flown in order before the leg's goal (the MPC still avoids obstacles)."""

    approach_via_m: tuple[Vec2, ...] = Field((), description="xy via points home -> payload [m]; none.")
    transit_via_m: tuple[Vec2, ...] = Field((), description="xy via points payload -> drop-off [m]; none.")
    return_via_m: tuple[Vec2, ...] = Field((), description="xy via points drop-off -> home [m]; none.")
    via_radius_m: Pos = Field(0.6, description="Distance at which a via point counts as passed [m]; 0.6.")


class Flight(_Model):
    """Altitudes and speeds of the free-flight phases."""

    takeoff_altitude_m: Pos = Field(1.5, description="Altitude after take-off, above home [m]; 1.5.")
    safety_altitude_m: Pos = Field(1.0, description="z_min of eq. (24) outside the funnel [m]; 1.0.")
    cruise_altitude_m: Pos = Field(1.5, description="Altitude reference of approach/transit/return [m]; 1.5.")
    cruise_speed_m_s: Pos = Field(0.5, description="v_max of the carrot law (44) [m/s]; 0.5 (overrides mpc.v_max_m_s).")
    release_height_m: Pos = Field(0.05, description="Payload bottom above ground at release [m]; 0.05.")
    land_slow_height_m: Pos = Field(0.3, description="Membrane height below which the landing slows [m]; 0.3.")
    touchdown_speed_m_s: Pos = Field(0.12, description="Descent speed for the last land_slow_height_m [m/s]; 0.12.")
    arrive_radius_m: Pos = Field(0.15, description="xy distance that counts as arrived [m]; 0.15.")
    land_descent_m_s: Pos = Field(0.4, description="Descent speed of the final landing [m/s]; 0.4.")


class Grasp(_Model):
    """Grasp sequence around the force controller (the controller itself is `force:`, Table 2)."""

    nominal_force_n: Pos = Field(2.0, description="Activation force tracked in contact [N]; 2.0 (paper).")
    engage_height_m: Pos = Field(0.12, description="Membrane height above the payload top at which zeta "
                                 "switches to force mode (final descent at force.approach_speed_m_s) [m]; 0.12.")
    lift_height_m: Pos = Field(0.8, description="Climb after jamming before weighing [m]; 0.8.")
    lift_speed_m_s: Pos = Field(0.3, description="Climb speed after jamming [m/s]; 0.3.")
    max_attempts: int = Field(2, ge=1, le=5, description="Grasp attempts before aborting; 2 (retry once).")


class Timeouts(_Model):
    """Limits after which the planner aborts to a safe state (vehicle time unless noted)."""

    preflight_s: Pos = Field(20.0, description="Link, params, gripper and camera checks [s]; 20.")
    takeoff_s: Pos = Field(30.0, description="Arm to take-off altitude [s]; 30.")
    approach_s: Pos = Field(180.0, description="Take-off to contact [s]; 180.")
    target_lost_s: Pos = Field(8.0, description="No detection after a lock, while approaching [s]; 8.")
    search_s: Pos = Field(20.0, description="Hover at the estimate without any detection [s]; 20.")
    search_budget_s: float = Field(60.0, ge=0.0, description="Then search the disc the uncertainty and the "
                                   "estimate's error leave open for at most this long [s]; 0: abort at once; 60.")
    contact_s: Pos = Field(30.0, description="Contact to CLOSE, and CLOSE to jammed (each) [s]; 30.")
    transit_s: Pos = Field(180.0, description="Lift to release and release to home [s]; 180.")
    land_s: Pos = Field(40.0, description="Land command to disarm [s]; 40.")
    link_lost_s: Pos = Field(3.0, description="Nothing (heartbeat or telemetry) from the vehicle for this long is a lost link [s] (vehicle time in lockstep, wall time otherwise); 3.")


class Vehicle(_Model):
    """What the GCS assumes about the airframe (the simulator's truth is in `sim:`)."""

    mass_kg: Pos = Field(1.84, description="Take-off mass incl. gripper [kg]; 1.84 (paper's hexacopter).")
    body_radius_m: Pos = Field(0.35, description="r_B, inflates obstacles (overrides mpc.body_radius_m) [m]; 0.35.")
    gripper_offset_m: float = Field(0.109, ge=0.0, description="Body origin above the open membrane's lowest "
                                    "point [m]; 0.109 (the authors' UG mount).")
    rest_height_m: float = Field(0.07, ge=0.0, description="Body origin above the ground while the vehicle "
                                 "stands on its membrane (squashed under its weight) [m]; measure it on the "
                                 "airframe; 0.07 (the authors' hexacopter on its UG). Anchors the frame's z.")
    offboard_loss_timeout_s: Pos = Field(1.0, description="Required COM_OF_LOSS_T upper bound [s]; 1.0.")
    control_rate_hz: Pos = Field(100.0, description="Planner/setpoint tick in vehicle time [Hz]; 100 (paper).")
    mpc_rate_hz: Pos = Field(20.0, description="MPC re-solve rate [Hz]; 20 (u held in between).")
    max_thrust_n: Pos | None = Field(None, description="Total thrust at full command [N] from a thrust stand; "
                                     "default none: fitted in flight from the empty and loaded hover.")
    rotor_curve_factor: float | None = Field(None, ge=0.0, le=1.0, description="The rotors' true thrust curve k "
                                             "(thrust ~ (1-k) u + k u^2, thrust stand); default none: THR_MDL_FAC "
                                             "is right.")
    autopilot: str = Field("px4", description="Autopilot family (`gcs.autopilot.PROFILES`: its modes, parameter "
                           "names, failsafe codes); `run --autopilot` overrides it; px4.")

    @field_validator("autopilot")
    @classmethod
    def _known_autopilot(cls, name: str) -> str:
        if name.strip().lower() not in PROFILES:
            msg = f"unknown autopilot {name!r}; choose one of: {', '.join(sorted(PROFILES))}"
            raise ValueError(msg)
        return name.strip().lower()


class Control(_Model):
    """Low-level control (paper Fig. 3), load-cell trust and the airframe's carrying capacity."""

    low_level: Literal["px4_velocity", "paper"] = Field(
        "px4_velocity", description="Trajectory mode flown by the autopilot's velocity loop (px4_velocity) or by "
        "the GCS's SMC (40) + xy cascade as attitude + thrust (paper); force mode is always the latter; px4_velocity.")
    xy: XyCascadeConfig = Field(default_factory=XyCascadeConfig, description="xy cascade PID gains and tilt limit.")
    tare_hover_s: float = Field(1.0, ge=0.0, description="Hover before the final descent: TARE at its start, "
                                "the GCS's load-cell baseline over its second half [s]; 1.0 (0: no tare).")
    max_plausible_force_n: Pos = Field(40.0, description="|load-cell reading| above this is a sensor fault, not "
                                       "a contact [N]; 40 (beyond thrust and holding force).")
    hold_per_activation: Pos = Field(6.0, description="Holding force per activation force of the UG [N/N]; 6 "
                                     "(15 N at 2.5 N, the authors' hardware).")
    holding_margin: float = Field(1.5, ge=1.0, description="Payload weight x this must stay below the holding "
                                  "force [-]; 1.5 (manoeuvre loads).")
    thrust_margin: float = Field(1.3, ge=1.0, description="Total weight x this must stay below the maximal thrust "
                                 "[-]; 1.3 (control authority).")
    saturation_time_s: Pos = Field(1.0, description="Thrust at its limit this long in any phase is an abort [s]; 1.0.")


class Mission(_Model):
    """A complete mission (file format version 1)."""

    version: Literal[1] = Field(description="File format version; must be 1.")
    name: str = Field(description="Mission name (logs, plots, summary); required.")
    description: str = Field("", description="Free text.")
    home: Home
    frame: Frame = Field(default_factory=Frame, description="Anchoring of the mission frame; default origin: home.")
    payload: Payload
    dropoff: Dropoff
    obstacles: tuple[Obstacle, ...] = Field((), description="Ellipses the MPC avoids; default none.")
    route: Route = Route()
    flight: Flight = Flight()
    grasp: Grasp = Grasp()
    timeouts: Timeouts = Timeouts()
    vehicle: Vehicle = Vehicle()
    mpc: MpcConfig = Field(default_factory=MpcConfig, description="MPC settings; Tables 1 and 3.")
    force: ForceControlConfig = Field(default_factory=ForceControlConfig, description="Table 2.")
    camera: MissionCameraConfig = Field(default_factory=MissionCameraConfig, description="Camera size, FoV, mount, "
                                        "source (sim|none|realsense[:SERIAL]|replay:DIR) and required.")
    blob: BlobConfig = Field(default_factory=BlobConfig, description="Blob detector settings.")
    tracker: TrackerConfig = Field(default_factory=TrackerConfig, description="Payload tracker (c_lock).")
    control: Control = Field(default_factory=Control, description="Low-level control mode, tare, capacity.")
    link: Link = Field(default_factory=Link, description="MAVLink signing: require_signing, signing_key_file "
                       "(relative to the mission file); default: as the command line says.")
    # kept raw: the simulator's own model (hil_sim.config.sim.SimConfig) validates it at the composition
    # root (gcs.composition.sim_config), so the mission format does not import the simulator
    sim: dict[str, Any] | None = Field(None, description="Simulator world and ground truth (hil_sim's "
                                       "SimConfig); None for a real vehicle.")

    @model_validator(mode="after")
    def _altitudes(self) -> Mission:
        if self.flight.cruise_altitude_m < self.flight.safety_altitude_m:
            msg = f"flight.cruise_altitude_m must be >= flight.safety_altitude_m ({self.flight.safety_altitude_m})"
            raise ValueError(msg)
        return self

    def ellipses(self) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Obstacles as ((cx, cy), (a, b)) tuples."""
        return [(o.center_m, (o.semi_axes_m[0], o.semi_axes_m[1])) for o in self.obstacles]


# ---------------------------------------------------------------------------------------------- loading

def parse_mission(data: object, file: Path | str = "<string>") -> Mission:
    """Validate already-parsed YAML data (a mapping) into a `Mission`.

    Raises:
        MissionFileError: the data breaks a rule (message names file, path, rule and value).
    """
    if not isinstance(data, dict):
        raise MissionFileError(file, "$", "top level must be a mapping", type(data).__name__)
    check_values(data, file)  # non-finite, overflowing, huge: refused by path before any rule
    if "version" not in data:
        raise MissionFileError(file, "$.version", "required field is missing (first line: version: 1)",
                               show_value=False)
    if data["version"] != SUPPORTED_VERSION or isinstance(data["version"], bool):
        raise MissionFileError(file, "$.version", f"unsupported version; this aerograsp reads version "
                               f"{SUPPORTED_VERSION}", data["version"])
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        raise from_validation_error(file, exc) from None
    check_values(mission.model_dump(), file)  # strings pydantic read as numbers ("inf", "1e400")
    try:
        _check_geometry(mission, file)
    except (ArithmeticError, ValueError) as exc:
        if isinstance(exc, MissionFileError):
            raise
        raise MissionFileError(file, "$", f"geometry check failed: {exc}", show_value=False) from None
    return mission


def load_mission(path: Path | str) -> Mission:
    """Read, validate and check a mission file.

    Raises:
        MissionFileError: unreadable, too large, binary or non-UTF-8 file, bad or hostile YAML
            (gcs/mission/safe_yaml.py), or any rule of the format broken.
    """
    path = Path(path)
    data = load_yaml_file(path)  # size, encoding, depth, alias and duplicate-key limits (safe_yaml.py)
    return parse_mission(data, path)


def _check_geometry(m: Mission, file: Path | str) -> None:
    ellipses = m.ellipses()
    r_b = m.vehicle.body_radius_m
    points = {
        "$.home.position_m": (m.home.position_m[:2], r_b),
        "$.payload.position_m": (m.payload.position_m[:2], r_b),
        "$.dropoff.center_m": (m.dropoff.center_m, r_b),
    }
    for path, (p, inflate) in points.items():
        i = inside_any(p, ellipses, inflate)
        if i is not None:
            name = m.obstacles[i].name or f"#{i}"
            rule = (f"lies inside obstacle {name} ($.obstacles[{i}]) inflated by the body radius "
                    f"{r_b} m")
            raise MissionFileError(file, path, rule, list(p))
    for leg in ("approach_via_m", "transit_via_m", "return_via_m"):
        for k, p in enumerate(getattr(m.route, leg)):
            i = inside_any(p, ellipses, r_b)
            if i is not None:
                name = m.obstacles[i].name or f"#{i}"
                rule = f"via point lies inside obstacle {name} ($.obstacles[{i}]) inflated by {r_b} m"
                raise MissionFileError(file, f"$.route.{leg}[{k}]", rule, list(p))
    if ellipses:
        goals = [m.payload.position_m[:2], m.dropoff.center_m]
        ok = reachable(m.home.position_m[:2], goals, ellipses, inflate_m=r_b)
        for path, p, good in zip(("$.payload.position_m", "$.dropoff.center_m"), goals, ok, strict=True):
            if not good:
                rule = "cannot be reached from home without crossing an obstacle (inflated by r_B)"
                raise MissionFileError(file, path, rule, list(p))
