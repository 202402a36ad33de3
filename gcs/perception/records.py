"""Detection records for the flight log: one row per candidate blob (or per empty frame)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["RECORD_FIELDS", "DetectionRecord"]

NAN = math.nan


@dataclass(frozen=True, slots=True)
class DetectionRecord:
    """What perception made of one blob of one frame.

    Attributes:
        t_s: frame capture time, vehicle time [s]; seq: frame sequence number.
        u_px, v_px: blob centroid [px] (nan for a frame without blobs); area_px: blob area.
        depth_m: median z-depth over the blob [m].
        x_m, y_m, z_m: p_vis, the payload centre in world ENU [m] (nan when not computed).
        accepted: the tracker took it as the payload.
        reason: "" when accepted, else why not ("no blob", "too large", "gated out", ...).
        c_lock: the tracker's c_lock after this record (eq. 18).
    """

    t_s: float
    seq: int
    u_px: float = NAN
    v_px: float = NAN
    area_px: int = 0
    depth_m: float = NAN
    x_m: float = NAN
    y_m: float = NAN
    z_m: float = NAN
    accepted: bool = False
    reason: str = ""
    c_lock: int = 0

    def as_row(self) -> dict[str, float | int | str | bool]:
        """The record as a flat dict of column -> value (for the flight log's table)."""
        return asdict(self)


RECORD_FIELDS: tuple[str, ...] = tuple(DetectionRecord.__dataclass_fields__)
