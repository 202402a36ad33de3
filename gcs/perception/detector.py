"""Blob detection by colour and size on RGB, median depth over the blob, pinhole deprojection.

The paper's pipeline ("Object detection pipeline"): blob detection on the RGB image by colour
and size, the blob's centroid deprojected with the pinhole model and the depth to a 3-D point in
the camera frame. Steps here:

1. HSV threshold (hue may wrap around 0 for red) and a morphological opening against specks.
   Images wider than `search_max_width_px` are searched at 1/2 (1/4...) resolution first and
   thresholded in full only in the padded boxes found there (same blobs, half the time).
2. Outer contours; each is a candidate with its centroid and area (pixel moments of the mask
   inside the contour) and bounding box.
3. Depth: the median over the blob's pixels whose depth is valid (non-zero, not saturated), taken on
   the mask eroded by one pixel so anti-aliased edge pixels (mixed with the background's depth)
   do not count. Too few valid pixels -> rejected.
4. Size: the blob's metric extent (bounding box in pixels x depth / focal length) must not
   exceed `max_size_factor` times the payload's largest silhouette (the diagonal of its side
   view), nor be below `min_size_factor` times its smallest dimension. A partly occluded or
   partly out-of-view payload is smaller, so it passes; a much larger object of the same colour
   at any range fails.
5. The point: the centroid ray scaled to the median z-depth, pushed along the ray by the
   distance from the visible surface to the payload's centre (pi/4 of its radius for the
   front half of a cylinder), so the result is the payload's centre, not its skin.

Sans-IO: a pure function of the frame and the configs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from aerocommon.camera.wire import CameraFrame
from gcs.perception.config import BlobConfig

__all__ = ["REJECT_DEPTH", "REJECT_SIZE_LARGE", "REJECT_SIZE_SMALL", "Blob", "BlobDetector"]

REJECT_SIZE_LARGE = "too large"
REJECT_SIZE_SMALL = "too small"
REJECT_DEPTH = "no valid depth"
# the largest Z16 count at 1 mm per count: a sensor's saturated or overflowed depth, never a measurement
SATURATED_DEPTH_M = 65.535 * 0.999
REJECT_AREA = "area out of range"
# Mean distance from the visible front half of a cylinder's side to its axis, as a fraction of
# the radius: the area-weighted mean of cos(phi) over phi in [-pi/2, pi/2] is pi/4.
_SURFACE_TO_AXIS = math.pi / 4.0


@dataclass(frozen=True, slots=True)
class Blob:
    """One colour blob and what the detector made of it.

    Attributes:
        u_px, v_px: centroid [px]; area_px: pixel count; bbox_px: (x, y, w, h).
        depth_m: median z-depth over the blob [m] (nan when none was valid).
        size_m: largest metric extent of the blob [m] (nan without depth).
        touches_border: the blob reaches the image edge (the payload may be cut off).
        p_cam_m: payload centre in the optical frame [m], None when rejected.
        reject_reason: None when accepted, else why not.
    """

    u_px: float
    v_px: float
    area_px: int
    bbox_px: tuple[int, int, int, int]
    depth_m: float
    size_m: float
    touches_border: bool
    p_cam_m: NDArray[np.float64] | None
    reject_reason: str | None

    @property
    def accepted(self) -> bool:
        """True when the blob passed every test."""
        return self.reject_reason is None


class BlobDetector:
    """Finds the payload's blobs in a frame: `detect(frame) -> list[Blob]`, accepted first, largest first."""

    def __init__(self, blob: BlobConfig) -> None:
        self._cfg = blob
        lo, hi = blob.hsv_low, blob.hsv_high
        # Hue wraps (red): low H > high H means [low, 179] or [0, high].
        if lo[0] <= hi[0]:
            self._ranges = [(np.array(lo, np.uint8), np.array(hi, np.uint8))]
        else:
            self._ranges = [
                (np.array(lo, np.uint8), np.array((179, hi[1], hi[2]), np.uint8)),
                (np.array((0, lo[1], lo[2]), np.uint8), np.array(hi, np.uint8)),
            ]
        k = blob.morph_kernel_px
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)) if k > 1 else None
        self._erode = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
        d, h = blob.target_diameter_m, blob.target_height_m
        self._max_size_m = blob.max_size_factor * math.hypot(d, h)
        self._min_size_m = blob.min_size_factor * min(d, h)
        self._surface_to_center_m = _SURFACE_TO_AXIS * d / 2.0

    def mask(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """Binary mask (0/255) of the pixels in the colour range, after the opening."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        mask = cv2.inRange(hsv, *self._ranges[0])
        for lo, hi in self._ranges[1:]:
            mask = cv2.bitwise_or(mask, cv2.inRange(hsv, lo, hi))
        if self._kernel is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel)
        return cast("NDArray[np.uint8]", mask)

    def _regions(self, rgb: NDArray[np.uint8]) -> list[tuple[int, int, NDArray[np.uint8]]]:
        """(x0, y0, mask) of the image regions that may hold blobs.

        Large images are searched at 1/2 (1/4, ...) resolution first (every s-th pixel, no
        opening, as a 3 px opening would erase distant payloads there); only the padded boxes
        around what is found there are thresholded at full resolution, so blob geometry and
        depth are as exact as a full-resolution pass. This halves the time at 640x480.
        """
        h, w = rgb.shape[:2]
        s = 1
        while self._cfg.search_max_width_px and w // s > self._cfg.search_max_width_px:
            s *= 2
        if s == 1:
            return [(0, 0, self.mask(rgb))]
        # cv2.resize (nearest) rather than rgb[::s, ::s]: numpy's strided copy costs 4x more.
        small = cv2.resize(rgb, (w // s, h // s), interpolation=cv2.INTER_NEAREST)
        hsv = cv2.cvtColor(small, cv2.COLOR_RGB2HSV)
        coarse = cv2.inRange(hsv, *self._ranges[0])
        for lo, hi in self._ranges[1:]:
            coarse = cv2.bitwise_or(coarse, cv2.inRange(hsv, lo, hi))
        contours, _ = cv2.findContours(coarse, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pad = 2 * s
        boxes = []
        for c in contours:
            x, y, bw, bh = cv2.boundingRect(c)
            boxes.append(
                [
                    max(0, x * s - pad),
                    max(0, y * s - pad),
                    min(w, (x + bw) * s + pad),
                    min(h, (y + bh) * s + pad),
                ]
            )
        boxes = _merge_overlapping(boxes)
        return [(x0, y0, self.mask(rgb[y0:y1, x0:x1])) for x0, y0, x1, y1 in boxes]

    def detect(self, frame: CameraFrame) -> list[Blob]:
        """All candidate blobs of the frame, accepted ones first, then by area (largest first)."""
        blobs: list[Blob] = []
        for x0, y0, mask in self._regions(frame.rgb):
            # Outer contours, not connectedComponentsWithStats: on a sparse mask they cost ~1/30 as
            # much (0.06 vs 2 ms at 640x480 here); each blob's pixels are taken inside its box.
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            for contour in contours:
                blob = self._blob(frame, mask, contour, x0, y0)
                if blob is not None:
                    blobs.append(blob)
        blobs.sort(key=lambda b: (not b.accepted, -b.area_px))
        return blobs

    def _blob(
        self, frame: CameraFrame, mask: NDArray[np.uint8], contour: cv2.typing.MatLike, x0: int, y0: int
    ) -> Blob | None:
        cfg = self._cfg
        k = frame.intrinsics
        rx, ry, w, h = (int(c) for c in cv2.boundingRect(contour))
        if w * h < cfg.min_area_px:
            return None  # specks are not candidates worth recording
        roi = np.zeros((h, w), np.uint8)
        cv2.drawContours(roi, [contour], -1, 255, thickness=cv2.FILLED, offset=(-rx, -ry))
        roi &= mask[ry : ry + h, rx : rx + w]
        m = cv2.moments(roi, binaryImage=True)
        area = int(m["m00"])
        if area < cfg.min_area_px:
            return None
        x, y = x0 + rx, y0 + ry
        u, v = x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]
        border = x == 0 or y == 0 or x + w >= k.width_px or y + h >= k.height_px
        bbox = (x, y, w, h)
        if area > cfg.max_area_fraction * k.width_px * k.height_px:
            return Blob(u, v, area, bbox, math.nan, math.nan, border, None, REJECT_AREA)
        z = self._median_depth(roi, frame.depth_m[y : y + h, x : x + w])
        if math.isnan(z):
            return Blob(u, v, area, bbox, z, math.nan, border, None, REJECT_DEPTH)
        size_m = max(w / k.fx_px, h / k.fy_px) * z
        reason = None
        if size_m > self._max_size_m:
            reason = REJECT_SIZE_LARGE
        elif size_m < self._min_size_m:
            reason = REJECT_SIZE_SMALL
        p_cam = None
        if reason is None:
            p_cam = k.deproject(u, v, z)
            p_cam = p_cam + p_cam / np.linalg.norm(p_cam) * self._surface_to_center_m
        return Blob(u, v, area, bbox, z, size_m, border, p_cam, reason)

    def _median_depth(self, roi: NDArray[np.uint8], depth_m: NDArray[np.float32]) -> float:
        inner = cv2.erode(roi, self._erode)
        n_all = cv2.countNonZero(roi)
        if cv2.countNonZero(inner) < max(3, n_all // 4):
            inner = roi  # thin blobs (a sliver at the image edge): use every pixel
        d = depth_m[inner > 0]
        valid = d[(d > 0.0) & (d < SATURATED_DEPTH_M)]  # 0: no return / hole; u16 max: saturated; nan fails both
        if valid.size == 0 or valid.size < self._cfg.min_valid_depth_fraction * d.size:
            return math.nan
        return float(np.median(valid))


def _merge_overlapping(boxes: list[list[int]]) -> list[list[int]]:
    """Union boxes (x0, y0, x1, y1) that overlap until none do (few boxes: quadratic is fine)."""
    merged = True
    while merged:
        merged = False
        out: list[list[int]] = []
        for b in boxes:
            for o in out:
                if b[0] < o[2] and o[0] < b[2] and b[1] < o[3] and o[1] < b[3]:
                    o[:] = [min(o[0], b[0]), min(o[1], b[1]), max(o[2], b[2]), max(o[3], b[3])]
                    merged = True
                    break
            else:
                out.append(b)
        boxes = out
    return boxes
