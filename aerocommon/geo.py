"""PX4's local map projection: WGS84 latitude/longitude <-> a local tangent plane, on PX4's sphere.

PX4 (`lib/geo/geo.cpp`, `MapProjection::project` / `reproject`) maps a point to its local frame with
an azimuthal equidistant projection around a reference point on a sphere of radius
`CONSTANTS_RADIUS_OF_EARTH` (`aerocommon.constants.EARTH_RADIUS_M`, 6 371 000 m): the distance and
the bearing from the reference are kept exactly. The same formulas here, in double precision,
keep a geodetic mission frame (GCS) and the simulator's GPS in agreement with a real PX4.
North/east are PX4's local x/y; callers turn them into ENU.
"""

from __future__ import annotations

import math

from aerocommon.constants import EARTH_RADIUS_M

__all__ = ["map_projection_project", "map_projection_reproject"]


def map_projection_project(ref_lat_deg: float, ref_lon_deg: float, lat_deg: float,
                           lon_deg: float) -> tuple[float, float]:
    """(north, east) [m] of (lat, lon) [deg] in the tangent plane around (ref_lat, ref_lon)."""
    ref_lat, lat = math.radians(ref_lat_deg), math.radians(lat_deg)
    d_lon = math.radians(lon_deg) - math.radians(ref_lon_deg)
    sin_lat, cos_lat, cos_d_lon = math.sin(lat), math.cos(lat), math.cos(d_lon)
    arg = min(1.0, max(-1.0, math.sin(ref_lat) * sin_lat + math.cos(ref_lat) * cos_lat * cos_d_lon))
    c = math.acos(arg)  # the angle at the Earth's centre; only k needs it, so its rounding near 0 is harmless
    k = c / math.sin(c) if abs(c) > 0.0 else 1.0
    north = k * (math.cos(ref_lat) * sin_lat - math.sin(ref_lat) * cos_lat * cos_d_lon) * EARTH_RADIUS_M
    east = k * cos_lat * math.sin(d_lon) * EARTH_RADIUS_M
    return north, east


def map_projection_reproject(ref_lat_deg: float, ref_lon_deg: float, north_m: float,
                             east_m: float) -> tuple[float, float]:
    """(lat, lon) [deg] of the tangent-plane point (north, east) [m] around (ref_lat, ref_lon)."""
    x, y = north_m / EARTH_RADIUS_M, east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c == 0.0:
        return ref_lat_deg, ref_lon_deg
    ref_lat = math.radians(ref_lat_deg)
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(ref_lat) + x * sin_c * math.cos(ref_lat) / c)
    lon = math.radians(ref_lon_deg) + math.atan2(y * sin_c, c * math.cos(ref_lat) * cos_c - x * math.sin(ref_lat) * sin_c)
    return math.degrees(lat), math.degrees(lon)
