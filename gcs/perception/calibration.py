"""Colour calibration of the payload blob: an HSV range learned from a few labelled frames.

`learn_hsv_range(images, masks)` takes RGB frames and, for each, a mask of the payload's pixels,
and returns the HSV box (OpenCV ranges: H 0..179, S and V 0..255) that holds all but a `trim`
fraction of the labelled pixels, widened by `margin`. Hue is circular: the range is the shortest
arc that holds the labelled hues (the complement of the largest empty gap in their histogram), so
a red payload gets a wrapping range (low H > high H), which `BlobConfig` and the detector accept.
The result also says how many unlabelled pixels fall in the box (`background_fraction`), the
false-positive risk to check before flying with it. The range can equally be given by hand in the
mission (`blob.hsv_low`, `blob.hsv_high`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from gcs.perception.config import BlobConfig

__all__ = ["HsvCalibration", "learn_hsv_range"]


@dataclass(frozen=True, slots=True)
class HsvCalibration:
    """A learned HSV box and how well it separates the labelled pixels from the rest."""

    hsv_low: tuple[int, int, int]
    hsv_high: tuple[int, int, int]
    inlier_fraction: float  # labelled pixels inside the box
    background_fraction: float  # unlabelled pixels inside the box

    def blob_config(self, base: BlobConfig | None = None) -> BlobConfig:
        """`base` (default settings) with this colour range."""
        data = (base or BlobConfig()).model_dump()
        data.update(hsv_low=self.hsv_low, hsv_high=self.hsv_high)
        return BlobConfig.model_validate(data)


def _in_box(hsv: NDArray[np.uint8], lo: tuple[int, int, int], hi: tuple[int, int, int]) -> NDArray[np.bool_]:
    h, s, v = hsv[..., 0].astype(int), hsv[..., 1].astype(int), hsv[..., 2].astype(int)
    in_h = (h >= lo[0]) & (h <= hi[0]) if lo[0] <= hi[0] else (h >= lo[0]) | (h <= hi[0])
    return np.asarray(in_h & (s >= lo[1]) & (s <= hi[1]) & (v >= lo[2]) & (v <= hi[2]))


def _hue_arc(hues: NDArray[np.int64], trim: float) -> tuple[int, int]:
    """(low, high) of the shortest circular arc of 0..179 holding all but `trim` of the hues."""
    hist = np.bincount(hues, minlength=180).astype(float)
    hist[hist < trim * hues.size / 2.0] = 0.0  # stray hues do not count as occupied
    occupied = np.flatnonzero(hist)
    if occupied.size == 0:
        occupied = np.unique(hues)
    gaps = np.diff(np.r_[occupied, occupied[0] + 180])  # gap after each occupied bin (circular)
    k = int(np.argmax(gaps))
    return int(occupied[(k + 1) % occupied.size]), int(occupied[k])  # the arc after the largest gap


def learn_hsv_range(
    images: Sequence[NDArray[np.uint8]], masks: Sequence[NDArray[np.bool_]], *,
    margin: tuple[int, int, int] = (4, 25, 25), trim: float = 0.02,
) -> HsvCalibration:
    """The HSV range of the labelled pixels (RGB images, boolean masks of the payload).

    Raises:
        ValueError: no image, mismatched shapes, or no labelled pixel.
    """
    if not images or len(images) != len(masks):
        msg = f"hsv calibration: need as many masks as images, at least one (got {len(images)}, {len(masks)})"
        raise ValueError(msg)
    hsvs = []
    for rgb, mask in zip(images, masks, strict=True):
        if rgb.shape[:2] != mask.shape or rgb.ndim != 3:
            msg = f"hsv calibration: mask {mask.shape} must match image {rgb.shape[:2]} (RGB HxWx3)"
            raise ValueError(msg)
        hsvs.append(cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV))
    fg = np.concatenate([h[m] for h, m in zip(hsvs, masks, strict=True)])
    bg = np.concatenate([h[~m] for h, m in zip(hsvs, masks, strict=True)])
    if fg.size == 0:
        msg = "hsv calibration: the masks label no pixel"
        raise ValueError(msg)
    h_lo, h_hi = _hue_arc(fg[:, 0].astype(np.int64), trim)
    q = 100.0 * trim / 2.0
    s_lo, v_lo = (int(np.percentile(fg[:, i], q)) for i in (1, 2))
    s_hi, v_hi = (int(np.percentile(fg[:, i], 100.0 - q)) for i in (1, 2))
    lo = ((h_lo - margin[0]) % 180, max(0, s_lo - margin[1]), max(0, v_lo - margin[2]))
    hi = ((h_hi + margin[0]) % 180, min(255, s_hi + margin[1]), min(255, v_hi + margin[2]))
    if (h_hi - h_lo) % 180 + 2 * margin[0] >= 179:  # the hues cover the whole circle
        lo, hi = (0, lo[1], lo[2]), (179, hi[1], hi[2])
    inl = float(np.mean(_in_box(fg[None], lo, hi)))
    bgf = float(np.mean(_in_box(bg[None], lo, hi))) if bg.size else 0.0
    return HsvCalibration(lo, hi, inl, bgf)
