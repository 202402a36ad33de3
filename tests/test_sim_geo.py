"""The simulator's GPS and global position against PX4's map projection (lib/geo, 6 371 000 m sphere).

PX4 reports GLOBAL_POSITION_INT as ``MapProjection::reproject`` of the local position around the
estimator origin (GPS_GLOBAL_ORIGIN), an azimuthal-equidistant projection on a sphere of
``CONSTANTS_RADIUS_OF_EARTH`` = 6 371 000 m. ``px4_reproject`` below is that C++ function transcribed
on its own (not the simulator's code), so the tests compare two implementations.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from aerocommon.constants import EARTH_RADIUS_M
from aerocommon.geo import map_projection_reproject as reproject
from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import PayloadConfig, SimConfig, VehicleParams
from hil_sim.px4.autopilot import Autopilot, AutopilotConfig
from hil_sim.px4.vehicle import px4_simulation
from mavlink_dialect import jamming_gripper as mav

PX4_RADIUS_OF_EARTH_M = 6_371_000.0  # PX4 lib/geo/geo.h CONSTANTS_RADIUS_OF_EARTH
ORIGIN = AutopilotConfig(origin_lat_deg=49.6266, origin_lon_deg=6.1590)


def px4_reproject(ref_lat_deg: float, ref_lon_deg: float, x_north_m: float, y_east_m: float) -> tuple[float, float]:
    """PX4's MapProjection::reproject (lib/geo/geo.cpp), line by line."""
    x_rad = x_north_m / PX4_RADIUS_OF_EARTH_M
    y_rad = y_east_m / PX4_RADIUS_OF_EARTH_M
    c = math.sqrt(x_rad * x_rad + y_rad * y_rad)
    ref_lat_rad, ref_lon_rad = math.radians(ref_lat_deg), math.radians(ref_lon_deg)
    if abs(c) > 0:
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat_rad = math.asin(cos_c * math.sin(ref_lat_rad) + (x_rad * sin_c * math.cos(ref_lat_rad)) / c)
        lon_rad = ref_lon_rad + math.atan2(y_rad * sin_c,
                                           c * math.cos(ref_lat_rad) * cos_c - x_rad * math.sin(ref_lat_rad) * sin_c)
        return math.degrees(lat_rad), math.degrees(lon_rad)
    return ref_lat_deg, ref_lon_deg


def test_that_the_earth_radius_is_px4s() -> None:
    assert EARTH_RADIUS_M == PX4_RADIUS_OF_EARTH_M


@pytest.mark.parametrize("ref", [(49.6266, 6.1590), (-33.9, 151.2), (78.2, 15.6), (0.0, -179.99)])
@pytest.mark.parametrize("offset", [(0.0, 0.0), (120.0, -80.0), (-2000.0, 1500.0), (30_000.0, 45_000.0)])
def test_that_the_projection_is_px4s_to_1e_9_deg(ref: tuple[float, float], offset: tuple[float, float]) -> None:
    got = reproject(ref[0], ref[1], offset[0], offset[1])
    assert got == pytest.approx(px4_reproject(ref[0], ref[1], offset[0], offset[1]), abs=1e-9)


def _built(ap: Autopilot, msg_id: int) -> mav.MAVLink_message:
    msg = ap.streams.build(msg_id)
    assert msg is not None
    return msg


@pytest.fixture
def far_vehicle() -> Iterator[tuple[Autopilot, tuple[float, float, float]]]:
    """The ideal preset (the world frame on the wire, no estimator noise), the vehicle 2.5 km from the origin."""
    cfg = SimConfig(vehicle=VehicleParams(start_position_m=(1500.0, -2000.0, 0.0)),
                    payload=PayloadConfig(enabled=False), realism=RealismConfig(preset="ideal"))
    with px4_simulation(cfg, egl=False) as sim:
        ap = Autopilot(sim, ORIGIN)
        ap.tick()
        yield ap, sim.truth().position_m


def test_that_global_position_int_is_the_projection_of_a_known_local_offset(
        far_vehicle: tuple[Autopilot, tuple[float, float, float]]) -> None:
    ap, (east, north, _) = far_vehicle
    lat, lon = px4_reproject(ORIGIN.origin_lat_deg, ORIGIN.origin_lon_deg, north, east)
    for msg_id in (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_GPS_RAW_INT):
        msg = _built(ap, msg_id)
        assert (msg.lat, msg.lon) == (round(lat * 1e7), round(lon * 1e7))  # degE7 on the wire
    assert ap.streams.geodetic_deg(ap.snapshot.position_m) == pytest.approx((lat, lon), abs=1e-9)
    # The WGS-84 equatorial radius (the old 6 378 137 m) would put it about 2.5 m (200+ degE7) north.
    old = ORIGIN.origin_lat_deg + math.degrees(north / 6_378_137.0)
    assert abs(round(old * 1e7) - round(lat * 1e7)) > 100


def test_that_global_position_is_local_position_around_the_estimator_origin() -> None:
    """PX4 (boot-relative local frame): GLOBAL_POSITION_INT = reproject(GPS_GLOBAL_ORIGIN, LOCAL_POSITION_NED)."""
    cfg = SimConfig(vehicle=VehicleParams(start_position_m=(-900.0, 1200.0, 0.0)), payload=PayloadConfig(enabled=False))
    with px4_simulation(cfg, egl=False) as sim:
        boot = sim.truth().position_m
        ap = Autopilot(sim, ORIGIN)
        for _ in range(50):
            sim.step_for(0.01)
            ap.tick()
        origin = px4_reproject(ORIGIN.origin_lat_deg, ORIGIN.origin_lon_deg, boot[1], boot[0])
        gpo = _built(ap, mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
        assert (gpo.latitude, gpo.longitude) == (round(origin[0] * 1e7), round(origin[1] * 1e7))
        local = _built(ap, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        assert math.hypot(local.x, local.y) < 0.5  # near the boot point, with the estimator's noise
        lat, lon = px4_reproject(origin[0], origin[1], local.x, local.y)
        gpi = _built(ap, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
        assert (gpi.lat, gpi.lon) == (round(lat * 1e7), round(lon * 1e7))
