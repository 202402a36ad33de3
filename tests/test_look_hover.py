"""The look hover before the final descent (issue 12, GCS side): where the vehicle takes its fresh,
close camera fix of the payload (gcs/mission/look_hover.py `look_point`)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gcs.mission import load_mission
from gcs.mission.build import mpc_config
from gcs.mission.look_hover import LOOK_BACK_M, LOOK_CLEAR_M, look_point
from gcs.mission.runner import MissionRunner
from gcs.mpc import TrajectoryMpc

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(name="garage", scope="module")
def fixture_garage() -> MissionRunner:
    m = load_mission(ROOT / "missions" / "parking_garage.yaml")
    return MissionRunner(m, mpc=TrajectoryMpc(mpc_config(m)))


def _camera(r: MissionRunner, x: float, y: float, h: float) -> tuple[float, float, float]:
    """(x, y, optical-axis azimuth) of the camera for the body at (x, y) with heading h."""
    cam = r.m.camera
    mx, my = cam.mount_pos_body_m[0], cam.mount_pos_body_m[1]
    return (x + mx * math.cos(h) - my * math.sin(h), y + mx * math.sin(h) + my * math.cos(h),
            h + math.radians(cam.mount_yaw_deg))


def _faces(r: MissionRunner, look: tuple[float, float, float], target: tuple[float, float, float]) -> None:
    cx, cy, az = _camera(r, *look)
    assert math.dist((cx, cy), target[:2]) == pytest.approx(LOOK_BACK_M, abs=1e-9)
    bearing = math.atan2(target[1] - cy, target[0] - cx)
    assert abs(math.remainder(bearing - az, 2 * math.pi)) < 1e-9  # the payload on the optical axis


def test_that_in_free_space_the_look_keeps_the_heading_and_puts_the_camera_0p35_m_from_the_payload(
        garage: MissionRunner) -> None:
    target = (8.0, 0.0, 0.04)  # the garage's open middle
    look = look_point(garage, target, 0.3)
    assert look[2] == pytest.approx(0.3)
    assert garage.clearance_at(look[:2]) >= LOOK_CLEAR_M
    _faces(garage, look, target)


def test_that_next_to_the_truck_the_look_turns_to_a_side_with_room_for_the_hull(garage: MissionRunner) -> None:
    target = (10.2, -3.4, 0.04)  # the garage's payload, 0.8 m north of the pickup truck
    # the camera looks to the body's right: facing east it looks south from north of the payload (room);
    # facing west it would look north from 0.45 m south of it, 0.35 m from the truck's ellipse
    for heading in (0.0, math.pi / 2, math.pi):
        look = look_point(garage, target, heading)
        assert garage.clearance_at(look[:2]) >= LOOK_CLEAR_M
        _faces(garage, look, target)
    assert look_point(garage, target, 0.0)[2] == pytest.approx(0.0)
    assert look_point(garage, target, math.pi)[2] != pytest.approx(math.pi)  # turned away from the truck
