"""Issue 13 items 3-4, sans-IO: the mission frame is anchored to the vehicle, and preflight reads the vehicle.

Real MAVLink messages (the generated dialect) are fed to `VehicleFacts` and `VehicleStateTracker`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fake_autopilot import FAKE

from aerocommon import frames
from aerocommon.constants import EARTH_RADIUS_M
from aerocommon.geo import map_projection_project, map_projection_reproject
from gcs.autopilot import PX4
from gcs.flight.preflight import VehicleFacts, anchor_offset, check_vehicle
from gcs.mission import load_mission
from gcs.mission.schema import Mission, parse_mission
from gcs.vehicle.state import VehicleStateTracker
from mavlink_dialect.codec import dialect

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
MAV = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
SAFE = {"NAV_DLL_ACT": 2.0, "COM_OBL_RC_ACT": 5.0, "NAV_RCL_ACT": 2.0}
_EST_OK = (dialect.ESTIMATOR_ATTITUDE | dialect.ESTIMATOR_VELOCITY_HORIZ | dialect.ESTIMATOR_VELOCITY_VERT
           | dialect.ESTIMATOR_POS_HORIZ_REL | dialect.ESTIMATOR_POS_VERT_ABS)


def _decoded(msg):  # type: ignore[no-untyped-def]
    """Encode and decode, as the link does."""
    return MAV.parse_char(msg.pack(MAV))


def _facts(battery: int = 80, est_flags: int | None = _EST_OK, rc_count: int | None = 8) -> VehicleFacts:
    f = VehicleFacts()
    gyro_acc = dialect.MAV_SYS_STATUS_SENSOR_3D_GYRO | dialect.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    f.handle(_decoded(MAV.sys_status_encode(gyro_acc, gyro_acc, gyro_acc, 250, 15800, 150, battery, 0, 0, 0, 0, 0, 0)))
    if est_flags is not None:
        f.handle(_decoded(MAV.estimator_status_encode(0, est_flags, 0, 0, 0, 0, 0, 0, 0, 0)))
    if rc_count is not None:
        f.handle(_decoded(MAV.rc_channels_encode(0, rc_count, *([1500] * 18), 200)))
    return f


class TestVehicleChecks:
    def test_that_a_safe_vehicle_passes_and_everything_is_printed(self) -> None:
        problems, lines = check_vehicle(_facts(), dict(SAFE), PX4)
        assert problems == []
        text = "\n".join(lines)
        for words in ("NAV_DLL_ACT = 2 (return)", "COM_OBL_RC_ACT = 5 (hold)", "RC receiver: present",
                      "ESTIMATOR_STATUS", "battery: 80 %, 15.80 V"):
            assert words in text

    @pytest.mark.parametrize(("change", "words"), [
        ({"NAV_DLL_ACT": 0.0}, "NAV_DLL_ACT = 0: the data-link-loss failsafe is disabled"),
        ({"NAV_DLL_ACT": 6.0}, "NAV_DLL_ACT = 6 (disarm)"),
        ({"COM_OBL_RC_ACT": 7.0}, "COM_OBL_RC_ACT = 7 (disarm)"),
        ({"COM_OBL_RC_ACT": 6.0}, "COM_OBL_RC_ACT = 6 (terminate)"),
    ])
    def test_that_unsafe_failsafe_actions_refuse(self, change: dict[str, float], words: str) -> None:
        problems, _ = check_vehicle(_facts(), {**SAFE, **change}, PX4)
        assert any(words in p for p in problems), problems

    def test_that_an_unhealthy_estimator_a_low_battery_or_no_health_at_all_refuse(self) -> None:
        problems, _ = check_vehicle(_facts(est_flags=_EST_OK | dialect.ESTIMATOR_GPS_GLITCH), SAFE, PX4)
        assert any("estimator not healthy" in p for p in problems)
        problems, _ = check_vehicle(_facts(battery=12), SAFE, PX4)
        assert any("battery at 12 %" in p for p in problems)
        problems, _ = check_vehicle(VehicleFacts(), SAFE, PX4)
        assert any("no estimator health" in p for p in problems)

    def test_that_sys_status_stands_in_for_estimator_status_and_no_rc_is_reported(self) -> None:
        problems, lines = check_vehicle(_facts(est_flags=None, rc_count=0), {**SAFE, "COM_OBL_RC_ACT": 0.0}, PX4)
        assert problems == []
        assert "RC receiver: absent" in lines and any("needs RC" in ln for ln in lines)
        assert any("SYS_STATUS" in ln and "ok" in ln for ln in lines)

    def test_that_the_embedded_simulator_only_warns_of_a_disabled_data_link_action(self) -> None:
        problems, lines = check_vehicle(_facts(), {**SAFE, "NAV_DLL_ACT": 0.0}, PX4, datalink_action_required=False)
        assert problems == [] and any(ln.startswith("warning: NAV_DLL_ACT = 0") for ln in lines)

    def test_that_unreadable_parameters_are_reported_not_guessed(self) -> None:
        problems, lines = check_vehicle(_facts(), {}, PX4)
        assert problems == [] and "NAV_DLL_ACT: not readable (data-link-loss action unknown)" in lines
        _, lines = check_vehicle(_facts(), {**SAFE, "NAV_DLL_ACT": 4.0}, PX4)
        assert "NAV_DLL_ACT = 4 (unknown)" in lines

    def test_that_the_advice_for_a_dropping_offboard_action_names_px4s_codes(self) -> None:
        problems, _ = check_vehicle(_facts(), {**SAFE, "COM_OBL_RC_ACT": 7.0}, PX4)
        assert any(p.endswith("use hold (5) or land (4)") for p in problems), problems


FAKE_SAFE = {"FK_GCS_ACT": 13.0, "FK_GUIDED_ACT": 11.0, "FK_RADIO_ACT": 12.0}  # return, hold, land


class TestVehicleChecksThroughAnotherAutopilot:
    """The same rules, judged by the fake family's names and codes (tests/fake_autopilot.py)."""

    def test_that_a_safe_fake_vehicle_passes_and_no_px4_name_is_printed(self) -> None:
        problems, lines = check_vehicle(_facts(), dict(FAKE_SAFE), FAKE)
        text = "\n".join(lines)
        assert problems == []
        for words in ("FK_GCS_ACT = 13 (return)", "FK_GUIDED_ACT = 11 (hold)", "FK_RADIO_ACT = 12 (land)"):
            assert words in text
        assert not any(name in text for name in PX4.params.values())

    @pytest.mark.parametrize(("change", "words"), [
        ({"FK_GCS_ACT": 10.0}, "FK_GCS_ACT = 10: the data-link-loss failsafe is disabled"),
        ({"FK_GCS_ACT": 14.0}, "FK_GCS_ACT = 14 (disarm): a link loss would drop the vehicle"),
        ({"FK_GUIDED_ACT": 14.0}, "FK_GUIDED_ACT = 14 (disarm): losing the GCS's setpoints would drop the vehicle; "
                                  "use hold (11) or land (12)"),
    ])
    def test_that_unsafe_fake_codes_refuse_by_meaning(self, change: dict[str, float], words: str) -> None:
        problems, _ = check_vehicle(_facts(), {**FAKE_SAFE, **change}, FAKE)
        assert any(words in p for p in problems), problems

    def test_that_px4_codes_under_px4_names_mean_nothing_to_the_fake(self) -> None:
        problems, lines = check_vehicle(_facts(rc_count=0), {**SAFE, "NAV_DLL_ACT": 6.0}, FAKE)
        assert problems == [] and "FK_GCS_ACT: not readable (data-link-loss action unknown)" in lines
        _, lines = check_vehicle(_facts(rc_count=0), {**FAKE_SAFE, "FK_GUIDED_ACT": 15.0}, FAKE)
        assert any(ln.startswith("note: FK_GUIDED_ACT = 15 needs RC") for ln in lines)  # 15 is a pilot mode


def _mission(**frame: object) -> Mission:
    import yaml

    data = yaml.safe_load(SHORT.read_text())
    data["home"] = {"position_m": [40.0, -25.0, 0.0], "tolerance_m": 0.5}
    if frame:
        data["frame"] = frame
    return parse_mission(data)


def _local_position(x_n: float, y_e: float, z_d: float):  # type: ignore[no-untyped-def]
    return _decoded(MAV.local_position_ned_encode(1000, x_n, y_e, z_d, 0.0, 0.0, 0.0))


class TestFrameAnchoring:
    @pytest.mark.parametrize("boot_relative", [True, False], ids=["boot-relative", "world"])
    def test_that_origin_home_maps_the_local_position_to_home_whichever_way_the_autopilot_reports(
            self, boot_relative: bool) -> None:
        m = _mission()
        body_z = m.vehicle.rest_height_m  # the body above the ground, standing on its membrane
        local_enu = (0.0, 0.0, 0.0) if boot_relative else (40.0, -25.0, body_z)
        tracker = VehicleStateTracker()
        n = frames.enu_to_ned(local_enu)
        tracker.handle(_local_position(float(n[0]), float(n[1]), float(n[2])))
        anchor = anchor_offset(m, local_enu, None)
        assert anchor.problem is None and anchor.offset_enu_m is not None
        tracker.anchor(anchor.offset_enu_m)
        assert np.allclose(tracker.state.position_enu_m, (40.0, -25.0, body_z))
        # the vehicle flies 3 m east, 1 m up: the mission frame follows, the local frame is untouched
        n = frames.enu_to_ned((local_enu[0] + 3.0, local_enu[1], local_enu[2] + 1.0))
        tracker.handle(_local_position(float(n[0]), float(n[1]), float(n[2])))
        assert np.allclose(tracker.state.position_enu_m, (43.0, -25.0, body_z + 1.0))
        assert np.allclose(tracker.state.local_position_enu_m, (local_enu[0] + 3.0, local_enu[1], local_enu[2] + 1.0))

    def test_that_a_geodetic_origin_places_the_autopilot_origin_and_checks_home(self) -> None:
        m = _mission(origin={"lat_deg": 49.6266, "lon_deg": 6.1590, "alt_m": 300.0})
        # the autopilot booted 40 m east, 25 m south of the mission origin, 2 m higher
        lat = 49.6266 + math.degrees(-25.0 / 6_371_000.0)
        lon = 6.1590 + math.degrees(40.0 / (6_371_000.0 * math.cos(math.radians(49.6266))))
        tracker = VehicleStateTracker()
        tracker.handle(_decoded(MAV.gps_global_origin_encode(round(lat * 1e7), round(lon * 1e7), 302_000, 0)))
        assert tracker.state.gps_origin is not None
        ok = anchor_offset(m, (0.1, -0.2, 0.0), tracker.state.gps_origin)
        assert ok.problem is None and ok.offset_enu_m is not None
        assert ok.offset_enu_m == pytest.approx((40.0, -25.0, 2.0), abs=0.02)
        far = anchor_offset(m, (3.0, 0.0, 0.0), tracker.state.gps_origin)
        assert far.offset_enu_m is None and far.problem is not None
        assert "3.00 m from home [40.0, -25.0]" in far.problem and "home.tolerance_m = 0.5 m" in far.problem

    def test_that_a_far_geodetic_origin_is_placed_as_px4_projects_it(self) -> None:
        """5 km off the mission origin (where a flat-earth shortcut is off by metres): PX4's projection
        keeps distance and bearing, so the offset is the great-circle distance along the bearing."""
        lat0, lon0 = 49.6266, 6.1590
        m = _mission(origin={"lat_deg": lat0, "lon_deg": lon0, "alt_m": 300.0})
        lat, lon = map_projection_reproject(lat0, lon0, 3000.0, -4000.0)  # 3 km north, 4 km west
        anchor = anchor_offset(m, (40.0 + 4000.0, -25.0 - 3000.0, 0.0), (lat, lon, 300.0))
        assert anchor.problem is None and anchor.offset_enu_m is not None
        assert anchor.offset_enu_m == pytest.approx((-4000.0, 3000.0, 0.0), abs=1e-6)

    def test_that_a_geodetic_origin_without_gps_global_origin_refuses(self) -> None:
        m = _mission(origin={"lat_deg": 49.6, "lon_deg": 6.1, "alt_m": 300.0})
        assert "no GPS_GLOBAL_ORIGIN" in (anchor_offset(m, (0.0, 0.0, 0.0), None).problem or "")

    def test_that_the_frame_section_defaults_to_home_and_rejects_bad_origins(self) -> None:
        assert load_mission(SHORT).frame.origin == "home" and load_mission(SHORT).home.tolerance_m == 0.5
        with pytest.raises(Exception, match="lat_deg"):
            _mission(origin={"lat_deg": 95.0, "lon_deg": 6.1, "alt_m": 300.0})


def _great_circle(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """Haversine distance [m] on PX4's sphere and the initial bearing [rad from north, clockwise]."""
    p0, p1, dl = math.radians(lat0), math.radians(lat), math.radians(lon - lon0)
    a = math.sin((p1 - p0) / 2) ** 2 + math.cos(p0) * math.cos(p1) * math.sin(dl / 2) ** 2
    bearing = math.atan2(math.sin(dl) * math.cos(p1), math.cos(p0) * math.sin(p1) - math.sin(p0) * math.cos(p1) * math.cos(dl))
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(a)), bearing


class TestPx4MapProjection:
    """`aerocommon.geo` is PX4's `map_projection_project`: azimuthal equidistant on a 6 371 000 m sphere."""

    def test_that_the_earth_radius_is_px4s(self) -> None:
        assert EARTH_RADIUS_M == 6_371_000.0  # CONSTANTS_RADIUS_OF_EARTH, lib/geo/geo.h

    @pytest.mark.parametrize(("ref", "point", "north_east"), [
        ((0.0, 0.0), (0.0, 1.0), (0.0, EARTH_RADIUS_M * math.pi / 180)),  # one degree along the equator
        ((0.0, 0.0), (1.0, 0.0), (EARTH_RADIUS_M * math.pi / 180, 0.0)),  # one degree up a meridian
        ((0.0, 0.0), (90.0, 0.0), (EARTH_RADIUS_M * math.pi / 2, 0.0)),  # the pole: a quarter circle north
        ((0.0, 0.0), (0.0, -90.0), (0.0, -EARTH_RADIUS_M * math.pi / 2)),  # a quarter of the equator west
        ((47.3977, 8.5456), (47.3977, 8.5456), (0.0, 0.0)),  # the reference itself (PX4 SITL's home)
    ])
    def test_that_known_points_project_where_the_sphere_puts_them(
            self, ref: tuple[float, float], point: tuple[float, float], north_east: tuple[float, float]) -> None:
        assert map_projection_project(*ref, *point) == pytest.approx(north_east, abs=1e-6)

    @pytest.mark.parametrize("point", [(47.4077, 8.5456), (47.3977, 8.5656), (47.3877, 8.5256), (48.0, 9.5),
                                       (46.2, 6.1)])
    def test_that_distance_and_bearing_from_the_reference_are_kept(self, point: tuple[float, float]) -> None:
        ref = (47.3977, 8.5456)
        north, east = map_projection_project(*ref, *point)
        distance, bearing = _great_circle(*ref, *point)
        assert math.hypot(north, east) == pytest.approx(distance, rel=1e-9)
        assert math.atan2(east, north) == pytest.approx(bearing, abs=1e-9)
        assert map_projection_reproject(*ref, north, east) == pytest.approx(point, abs=1e-9)
