"""Build the controllers a mission needs from its file, applying the mission-level settings once.

The mission states a thing once; where it overlaps a component's config the mission wins:
cruise speed -> MPC v_max (44c), body radius -> MPC r_B, the camera's FoV and mount -> the MPC's
perception cost, nominal force and vehicle mass -> the force controller, payload size -> the blob
detector, payload uncertainty -> the tracker's prior. (Recorded in docs/deviations.md.)
The simulator's world (`sim:` with the mission's camera) is built by the composition root,
`gcs.composition.sim_config`, since the GCS side does not import the simulator.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel

from gcs.force import ForceControlConfig
from gcs.mission.schema import Mission
from gcs.mpc import Ellipse, MpcCameraConfig, MpcConfig
from gcs.perception import PerceptionConfig

__all__ = ["force_config", "mpc_config", "mpc_obstacles", "perception_config"]

M = TypeVar("M", bound=BaseModel)


def _with(model: M, **update: Any) -> M:
    """A validated copy of a frozen model with some fields replaced."""
    return type(model).model_validate({**model.model_dump(), **update})


def mpc_config(m: Mission) -> MpcConfig:
    cam = m.camera
    mpc_cam = MpcCameraConfig(fov_h_deg=cam.hfov_deg, fov_v_deg=cam.vfov_deg, mount_yaw_deg=cam.mount_yaw_deg,
                              mount_pitch_down_deg=cam.mount_pitch_down_deg, offset_body_m=cam.mount_pos_body_m)
    return _with(m.mpc, v_max_m_s=m.flight.cruise_speed_m_s, body_radius_m=m.vehicle.body_radius_m,
                 camera=mpc_cam.model_dump())


def force_config(m: Mission) -> ForceControlConfig:
    return _with(m.force, nominal_force_n=m.grasp.nominal_force_n, empty_mass_kg=m.vehicle.mass_kg)


def perception_config(m: Mission) -> PerceptionConfig:
    blob = _with(m.blob, target_diameter_m=m.payload.size_m[0], target_height_m=m.payload.size_m[1])
    tracker = _with(m.tracker, prior_std_m=max(m.payload.uncertainty_m, 0.05))
    return PerceptionConfig(camera=m.camera, blob=blob, tracker=tracker)


def mpc_obstacles(m: Mission) -> list[Ellipse]:
    """The mission's ellipses in the MPC's form (full axes, eq. (28))."""
    return [Ellipse(o.center_m[0], o.center_m[1], 2.0 * o.semi_axes_m[0], 2.0 * o.semi_axes_m[1])
            for o in m.obstacles]
