"""The vehicle-state tracker: PX4 telemetry (NED/FRD) into ENU/FLU on vehicle time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerocommon import frames
from aerocommon.px4 import Px4Mode
from gcs.autopilot import FlightMode
from gcs.vehicle.state import VehicleStateTracker
from mavlink_dialect.codec import MavCodec, dialect


def _feed(tracker: VehicleStateTracker, codec: MavCodec, msg) -> bool:
    [decoded] = MavCodec(255, 190).feed(codec.encode(msg))
    return tracker.handle(decoded)


@pytest.fixture(name="px4")
def fixture_px4() -> MavCodec:
    return MavCodec(1, 1)


class TestVehicleStateTracker:
    def test_that_local_position_ned_becomes_enu_with_vehicle_time(self, px4) -> None:
        t = VehicleStateTracker()
        assert _feed(t, px4, px4.mav.local_position_ned_encode(12_340, 1.0, 2.0, -3.0, 0.5, -0.5, -1.0))
        s = t.state
        assert s.position_enu_m.tolist() == [2.0, 1.0, 3.0] and s.altitude_m == 3.0
        assert s.velocity_enu_m_s.tolist() == [-0.5, 0.5, 1.0]
        assert (s.position_t_s, s.t_s) == pytest.approx((12.34, 12.34))

    def test_that_heading_90_deg_ned_is_yaw_0_enu(self, px4) -> None:
        t = VehicleStateTracker()
        q_ned = frames.quat_from_euler(0.0, 0.0, math.pi / 2)
        _feed(t, px4, px4.mav.attitude_quaternion_encode(500, *q_ned, 0.1, 0.2, 0.3))
        s = t.state
        assert s.yaw_rad == pytest.approx(0.0, abs=1e-6) and s.roll_rad == pytest.approx(0.0, abs=1e-6)
        assert s.body_rates_flu_rad_s == pytest.approx([0.1, -0.2, -0.3])
        assert np.allclose(frames.quat_to_rotation(s.q_enu_flu), np.eye(3), atol=1e-6)

    def test_that_attitude_euler_and_quaternion_agree(self, px4) -> None:
        a, b = VehicleStateTracker(), VehicleStateTracker()
        roll, pitch, yaw = 0.1, -0.2, 2.5
        _feed(a, px4, px4.mav.attitude_encode(1000, roll, pitch, yaw, 0, 0, 0))
        _feed(b, px4, px4.mav.attitude_quaternion_encode(1000, *frames.quat_from_euler(roll, pitch, yaw), 0, 0, 0))
        assert a.state.yaw_rad == pytest.approx(b.state.yaw_rad, abs=1e-6)
        assert a.state.yaw_rad == pytest.approx(frames.yaw_ned_to_enu(yaw), abs=1e-6)
        assert a.state.pitch_rad == pytest.approx(-pitch, abs=1e-6)  # nose up: + in FRD, - in FLU

    def test_that_the_autopilot_heartbeat_gives_armed_and_the_neutral_mode(self, px4) -> None:
        t = VehicleStateTracker()
        base = dialect.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | dialect.MAV_MODE_FLAG_SAFETY_ARMED
        _feed(t, px4, px4.mav.heartbeat_encode(2, 12, base, Px4Mode.OFFBOARD.custom_mode, 4))
        assert t.state.armed and t.state.mode is FlightMode.EXTERNAL and t.state.heartbeats == 1
        assert t.state.mode_name == "OFFBOARD"  # PX4's own name, for the log

    def test_that_heartbeats_from_other_components_or_systems_are_ignored(self) -> None:
        t = VehicleStateTracker()
        camera, other = MavCodec(1, 100), MavCodec(2, 1)
        for c in (camera, other):
            assert not _feed(t, c, c.mav.heartbeat_encode(2, 12, 129, Px4Mode.AUTO_LAND.custom_mode, 4))
        assert not t.state.armed and t.state.mode is FlightMode.UNKNOWN and t.state.mode_name == ""

    def test_that_every_message_from_the_autopilot_counts_as_heard_but_not_other_systems(self, px4) -> None:
        t, other = VehicleStateTracker(), MavCodec(2, 1)
        _feed(t, px4, px4.mav.local_position_ned_encode(1_000, 0, 0, 0, 0, 0, 0))
        _feed(t, px4, px4.mav.ug_gripper_status_encode(1_000_000, 0.0, 1.0, 0.0, 0, 0, 0))
        _feed(t, other, other.mav.local_position_ned_encode(1_000, 0, 0, 0, 0, 0, 0))
        assert t.heard == 2 and t.state.heartbeats == 0  # the link watchdog's input (gcs.flight.flight)

    def test_that_landed_state_and_gripper_status_are_tracked(self, px4) -> None:
        t = VehicleStateTracker()
        _feed(t, px4, px4.mav.extended_sys_state_encode(0, dialect.MAV_LANDED_STATE_IN_AIR))
        assert t.state.in_air and not t.state.on_ground
        _feed(t, px4, px4.mav.ug_gripper_status_encode(20_000_000, -1.96, 0.0, 0.2, 2, 1, 1))
        g = t.state.gripper
        assert (g.force_n, g.beta, g.payload_attached, g.closed) == (pytest.approx(-1.96), 0.0, True, True)
        assert g.payload_mass_kg == pytest.approx(0.2) and t.state.t_s == pytest.approx(20.0)

    def test_that_vehicle_time_never_goes_backwards(self, px4) -> None:
        t = VehicleStateTracker()
        _feed(t, px4, px4.mav.local_position_ned_encode(5000, 0, 0, 0, 0, 0, 0))
        _feed(t, px4, px4.mav.attitude_encode(4000, 0, 0, 0, 0, 0, 0))
        assert t.state.t_s == pytest.approx(5.0) and t.state.attitude_t_s == pytest.approx(4.0)


class TestEstimatorReset:
    def _feed_at(self, t: VehicleStateTracker, px4: MavCodec, k: int, north_m: float, counter: int) -> None:
        ms = 10 * k
        _feed(t, px4, px4.mav.local_position_ned_encode(ms, north_m, 0.0, -1.0, 0.0, 0.0, 0.0))
        if k % 3 == 0:  # ODOMETRY at ~30 Hz, as PX4 streams it
            _feed(t, px4, px4.mav.odometry_encode(ms * 1000, dialect.MAV_FRAME_LOCAL_NED, dialect.MAV_FRAME_BODY_FRD,
                                                  north_m, 0.0, -1.0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0, 0, 0,
                                                  [math.nan] + [0.0] * 20, [math.nan] + [0.0] * 20, counter,
                                                  dialect.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100))

    def test_that_a_position_reset_is_absorbed_into_the_mission_frame_and_refined_on_fresh_samples(self, px4) -> None:
        rng = np.random.default_rng(3)
        t = VehicleStateTracker()
        t.anchor((5.0, 0.0, 0.0))
        seen = []
        for k in range(60):  # hovering; the estimate jumps 0.4 m north at k = 30 (EKF2 noise 2 cm)
            jump = 0.4 if k >= 30 else 0.0
            self._feed_at(t, px4, k, jump + rng.normal(0.0, 0.02), 1 if k >= 30 else 0)
            seen.append(float(t.state.position_enu_m[1]))
        assert t.estimator_resets == 1
        assert t.last_reset_delta_enu_m is not None
        assert t.last_reset_delta_enu_m[1] == pytest.approx(0.4, abs=0.02)  # refined on 10 samples a side
        assert max(abs(y) for y in seen) < 0.08  # the mission frame never jumped
        assert t.origin_offset_enu_m[1] == pytest.approx(-0.4, abs=0.02) and t.origin_offset_enu_m[0] == 5.0

    def test_that_odometry_without_a_new_counter_changes_nothing(self, px4) -> None:
        t = VehicleStateTracker()
        for k in range(12):
            self._feed_at(t, px4, k, 0.0, 7)
        assert t.estimator_resets == 0 and t.origin_offset_enu_m.tolist() == [0.0, 0.0, 0.0]
