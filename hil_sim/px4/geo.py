"""PX4's local map projection (``lib/geo``): azimuthal equidistant on a sphere of ``EARTH_RADIUS_M``.

PX4 turns its local NED position into latitude/longitude with ``MapProjection::reproject`` around the
estimator's origin (GPS_GLOBAL_ORIGIN), on a sphere of ``CONSTANTS_RADIUS_OF_EARTH`` = 6 371 000 m
(:data:`aerocommon.constants.EARTH_RADIUS_M`); the simulator's GPS and global position do the same.
"""

from __future__ import annotations

import math

from aerocommon.constants import EARTH_RADIUS_M

__all__ = ["reproject"]


def reproject(ref_lat_deg: float, ref_lon_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """(lat, lon) [deg] of a point ``north_m``/``east_m`` from the reference, as PX4's ``reproject``."""
    x_rad = north_m / EARTH_RADIUS_M
    y_rad = east_m / EARTH_RADIUS_M
    c = math.sqrt(x_rad * x_rad + y_rad * y_rad)
    if c == 0.0:
        return ref_lat_deg, ref_lon_deg
    lat0 = math.radians(ref_lat_deg)
    sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * sin_lat0 + (x_rad * sin_c * cos_lat0) / c)
    lon = math.radians(ref_lon_deg) + math.atan2(y_rad * sin_c, c * cos_lat0 * cos_c - x_rad * sin_lat0 * sin_c)
    return math.degrees(lat), math.degrees(lon)
