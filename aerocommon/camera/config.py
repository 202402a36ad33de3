"""The RGB-D camera's optics and mount: what the simulator renders with and the GCS assumes.

One `CameraConfig` describes both the simulator's camera (`hil_sim.physics.camera`) and what the GCS
assumes about the real one, so the two cannot disagree; it lives in the neutral layer because
both ends read it. (The MPC keeps its own, smaller view of the camera, field of view and mount for
its perception cost, in `gcs.mpc.MpcCameraConfig`.)
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.types import Vec3

__all__ = ["CameraConfig"]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


class CameraConfig(BaseModel):
    """A D435-like RGB-D camera rigidly mounted on the vehicle.

    The optical frame is OpenCV's: x image right, y image down, z optical axis.
    """

    model_config = _FROZEN

    width_px: int = Field(640, gt=0, le=4096, description="Image width [px]. Default 640.")
    height_px: int = Field(480, gt=0, le=4096, description="Image height [px]. Default 480.")
    hfov_deg: float = Field(69.0, gt=1.0, lt=170.0, description="Horizontal FoV [deg]; D435 RGB 69.")
    vfov_deg: float = Field(42.0, gt=1.0, lt=170.0, description="Vertical FoV [deg]; D435 RGB 42.")
    rate_hz: float = Field(15.0, gt=0.0, le=90.0, description="Frame rate [Hz]. Default 15.")
    depth_min_m: float = Field(
        0.1, gt=0.0, description="Nearest valid depth [m]; closer reads 0. Default 0.1."
    )
    depth_max_m: float = Field(10.0, gt=0.0, le=65.0, description="Farthest valid depth [m]. Default 10.")
    mount_pos_body_m: Vec3 = Field(
        (0.0, -0.10, -0.03), description="Optical centre in body FLU [m]. Default (0, -0.10, -0.03)."
    )
    mount_yaw_deg: float = Field(
        -90.0,
        ge=-180.0,
        le=180.0,
        description="Optical axis azimuth in the body [deg]; 0 forward, -90 body -y (right). Default -90.",
    )
    mount_pitch_down_deg: float = Field(
        30.0, ge=-90.0, le=90.0, description="Optical axis below the body xy plane [deg]. Default 30."
    )
    rgb_noise_std: float = Field(2.0, ge=0.0, description="RGB noise std [0-255 counts]. Default 2.")
    depth_noise_rel: float = Field(
        0.005, ge=0.0, description="Depth noise std as a fraction of the depth [-]. Default 0.005."
    )
    renderer: str = Field(
        "auto",
        pattern="^(auto|egl|tiny)$",
        description="Simulator renderer: auto (EGL plugin, else TinyRenderer), egl or tiny. Default auto.",
    )

    @model_validator(mode="after")
    def _check_depth_range(self) -> CameraConfig:
        if self.depth_max_m <= self.depth_min_m:
            msg = (
                "camera depth range: depth_max_m must be > depth_min_m "
                f"(got {self.depth_min_m}..{self.depth_max_m})"
            )
            raise ValueError(msg)
        return self

    @property
    def fx_px(self) -> float:
        """Focal length along x [px] from the horizontal FoV."""
        return 0.5 * self.width_px / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy_px(self) -> float:
        """Focal length along y [px] from the vertical FoV."""
        return 0.5 * self.height_px / math.tan(math.radians(self.vfov_deg) / 2.0)
