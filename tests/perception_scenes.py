"""Helpers for the perception tests: a small pybullet world with the payload and a camera on a vehicle.

Not a test module: imported by tests/test_perception_*.py.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pybullet as p

from aerocommon.camera.wire import CameraFrame
from aerocommon.frames import camera_to_body_rotation, quat_from_yaw, quat_to_rotation
from gcs.perception.config import CameraConfig
from hil_sim.physics.camera import CameraRenderer, camera_pose_world, load_egl_plugin, unload_egl_plugin

GREEN = (0.1, 0.75, 0.15, 1.0)
RED = (0.8, 0.1, 0.1, 1.0)
GREY = (0.55, 0.55, 0.55, 1.0)
PAYLOAD_DIAMETER_M = 0.06
PAYLOAD_HEIGHT_M = 0.06


@dataclass
class Scene:
    """A pybullet DIRECT world with a ground plane and helpers to add objects and render."""

    client: int
    renderer: CameraRenderer | None = None

    def box(
        self,
        center_enu: tuple[float, float, float],
        half_extents: tuple[float, float, float],
        rgba: tuple[float, float, float, float] = GREY,
    ) -> int:
        vs = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba, physicsClientId=self.client
        )
        return p.createMultiBody(0, -1, vs, center_enu, physicsClientId=self.client)

    def cylinder(
        self,
        center_enu: tuple[float, float, float],
        diameter_m: float = PAYLOAD_DIAMETER_M,
        height_m: float = PAYLOAD_HEIGHT_M,
        rgba: tuple[float, float, float, float] = GREEN,
    ) -> int:
        vs = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=diameter_m / 2,
            length=height_m,
            rgbaColor=rgba,
            physicsClientId=self.client,
        )
        return p.createMultiBody(0, -1, vs, center_enu, physicsClientId=self.client)

    def payload(self, xy: tuple[float, float]) -> np.ndarray:
        """A payload standing on the ground at xy; returns its centre."""
        c = (xy[0], xy[1], PAYLOAD_HEIGHT_M / 2)
        self.cylinder(c)
        return np.array(c)

    def camera(self, spec: CameraConfig, seed: int = 0) -> CameraRenderer:
        self.renderer = CameraRenderer(self.client, spec, seed=seed)
        return self.renderer

    def render(self, body_pos: np.ndarray, q_wb: np.ndarray, t_us: int = 0) -> CameraFrame:
        assert self.renderer is not None
        pos, rot = camera_pose_world(body_pos, q_wb, self.renderer.spec)
        return self.renderer.render(pos, rot, t_us)


@contextmanager
def scene(egl: bool = False) -> Iterator[Scene]:
    """A fresh world; with egl=True the EGL plugin is loaded first (it only sees later bodies)."""
    cid = p.connect(p.DIRECT)
    try:
        if egl:
            load_egl_plugin(cid)
        s = Scene(cid)
        s.box((0.0, 0.0, -0.01), (20.0, 20.0, 0.01), GREY)
        yield s
    finally:
        unload_egl_plugin(cid)
        p.disconnect(cid)


def test_camera(**kw: object) -> CameraConfig:
    """A small camera for fast tests (same FoV and mount as the default)."""
    base: dict[str, object] = {"width_px": 320, "height_px": 240, "renderer": "tiny"}
    base.update(kw)
    return CameraConfig(**base)  # type: ignore[arg-type]


test_camera.__test__ = False  # type: ignore[attr-defined]  # not a pytest test despite the name


def vehicle_looking_at(
    target: np.ndarray,
    range_m: float,
    yaw_rad: float,
    spec: CameraConfig,
    u_off: float = 0.0,
    v_off: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Level vehicle pose (pos, q) whose camera sees `target` at `range_m` along the ray
    through normalised image coordinates (u_off, v_off) (0, 0 = image centre)."""
    q = quat_from_yaw(yaw_rad)
    r_wc = quat_to_rotation(q) @ camera_to_body_rotation(spec.mount_yaw_deg, spec.mount_pitch_down_deg)
    ray_cam = np.array([u_off, v_off, 1.0])
    ray_w = r_wc @ (ray_cam / np.linalg.norm(ray_cam))
    cam_pos = target - range_m * ray_w
    body_pos = cam_pos - quat_to_rotation(q) @ np.asarray(spec.mount_pos_body_m)
    return body_pos, q


def tan_half(deg: float) -> float:
    return math.tan(math.radians(deg) / 2)
