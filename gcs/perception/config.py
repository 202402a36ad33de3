"""Typed configuration of the camera, the blob detector and the payload tracker.

`CameraConfig` (optics and mount) lives in the neutral layer, `aerocommon.camera.config`, as the
simulator renders with it too; `MissionCameraConfig` adds which camera to fly with. The mission file
(`gcs.mission.schema`) holds these models; `PerceptionConfig` bundles camera, blob and tracker for
the pipeline.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.camera.config import CameraConfig
from aerocommon.constants import CAMERA_SPEC_HELP, CAMERA_SPEC_PATTERN

__all__ = ["BlobConfig", "CameraConfig", "MissionCameraConfig", "PerceptionConfig", "TrackerConfig"]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


class MissionCameraConfig(CameraConfig):
    """The mission's `camera:` section: the optics and mount, and which camera to fly with."""

    source: str = Field(
        "sim", pattern=CAMERA_SPEC_PATTERN,
        description=f"{CAMERA_SPEC_HELP} (`run --camera` overrides). Default sim.",
    )
    required: bool = Field(
        False, description="Refuse in preflight without a camera (none, or one that fails). Default false.")


class BlobConfig(BaseModel):
    """Colour and size of the payload blob.

    HSV uses OpenCV's ranges: H in 0..179, S and V in 0..255. The size test is metric (blob extent
    times depth over focal length), so it holds at every range; a partly hidden payload is smaller,
    never larger, so only the upper size limit is strict.
    """

    model_config = _FROZEN

    hsv_low: tuple[int, int, int] = Field(
        (40, 80, 40), description="Lower HSV bound (inclusive). Default green."
    )
    hsv_high: tuple[int, int, int] = Field((85, 255, 255), description="Upper HSV bound (inclusive).")
    min_area_px: int = Field(12, ge=1, description="Smallest blob [px^2] considered (noise). Default 12.")
    max_area_fraction: float = Field(
        0.5, gt=0.0, le=1.0, description="Largest blob as a fraction of the image area [-]. Default 0.5."
    )
    target_diameter_m: float = Field(0.06, gt=0.0, description="Payload diameter [m]. Default 0.06.")
    target_height_m: float = Field(0.06, gt=0.0, description="Payload height [m]. Default 0.06.")
    max_size_factor: float = Field(
        1.6,
        ge=1.0,
        description="Reject blobs whose metric extent exceeds this times the payload's. Default 1.6.",
    )
    min_size_factor: float = Field(
        0.2,
        ge=0.0,
        lt=1.0,
        description="Reject blobs smaller than this times the payload's (specks). Default 0.2.",
    )
    min_valid_depth_fraction: float = Field(
        0.3, gt=0.0, le=1.0, description="Blob pixels needing a valid depth [-]. Default 0.3."
    )
    search_max_width_px: int = Field(
        400,
        ge=0,
        description="Search wider images at 1/2, 1/4... resolution first, then refine in full [px]; 0 = off.",
    )
    morph_kernel_px: int = Field(
        3, ge=1, le=15, description="Opening kernel size [px]; 1 disables. Default 3."
    )

    @model_validator(mode="after")
    def _check_hsv(self) -> BlobConfig:
        limits = (179, 255, 255)
        for name, lo, hi, top in zip("HSV", self.hsv_low, self.hsv_high, limits, strict=True):
            if not 0 <= lo <= top or not 0 <= hi <= top:
                msg = f"blob hsv: {name} bounds must lie in 0..{top} (got {lo}..{hi})"
                raise ValueError(msg)
            if name != "H" and lo > hi:
                msg = f"blob hsv: {name} low must be <= high (got {lo} > {hi})"
                raise ValueError(msg)
        return self


class TrackerConfig(BaseModel):
    """Payload position filter, outlier gate, c_lock hysteresis and confirmation."""

    model_config = _FROZEN

    prior_std_m: float = Field(
        0.5, gt=0.0, description="Std of the mission's rough payload position [m]. Default 0.5."
    )
    meas_std_m: float = Field(0.01, gt=0.0, description="Measurement std at zero range [m]. Default 0.01.")
    meas_std_per_m: float = Field(
        0.01, ge=0.0, description="Extra measurement std per metre of range [m/m]. Default 0.01."
    )
    process_std_m_s: float = Field(
        0.01,
        ge=0.0,
        description="Random-walk std of the payload [m/sqrt(s)] (pushed by prop wash). Default 0.01.",
    )
    gate_sigma: float = Field(4.0, gt=0.0, description="Outlier gate on the innovation [sigma]. Default 4.")
    lock_on_count: int = Field(
        2, ge=1, description="Accepted detections in a row that set c_lock = 1. Default 2."
    )
    lost_timeout_s: float = Field(
        1.0, gt=0.0, description="Time without accepted detection before c_lock = 0 [s]."
    )
    confirm_count: int = Field(
        5, ge=1, description="Accepted detections needed to confirm the payload. Default 5."
    )
    confirm_std_m: float = Field(
        0.03,
        gt=0.0,
        description="Estimate std [m] below which (with confirm_count) it is confirmed. Default 0.03.",
    )
    reacquire_count: int = Field(
        8, ge=2, description="Rejected but mutually consistent detections in a row that restart the filter."
    )
    reacquire_spread_m: float = Field(
        0.05, gt=0.0, description="Spread [m] those detections must lie within."
    )


class PerceptionConfig(BaseModel):
    """Everything the perception pipeline needs (the mission file's `perception:` section)."""

    model_config = _FROZEN

    camera: CameraConfig = Field(default_factory=CameraConfig, description="Camera model and mount.")
    blob: BlobConfig = Field(default_factory=BlobConfig, description="Payload blob colour and size.")
    tracker: TrackerConfig = Field(default_factory=TrackerConfig, description="Payload tracker.")
    max_pose_age_s: float = Field(
        0.2,
        gt=0.0,
        description="Largest gap [s] between a frame and the nearest telemetry pose. Default 0.2.",
    )
