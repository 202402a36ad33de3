"""Setpoint builders (ENU/FLU -> NED/FRD), the sans-IO setpoint stream, PX4 modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerocommon import frames
from aerocommon.px4 import Px4Mode, decode_px4_mode
from gcs.link import SetpointStream, Target, attitude_thrust_msg, velocity_enu_msg
from gcs.link.setpoints import MASK_VELOCITY_ONLY, MASK_VELOCITY_YAW_RATE, velocity_body_msg
from gcs.link.testing import FakeClock
from mavlink_dialect.codec import MavCodec, dialect


@pytest.fixture(name="codec")
def fixture_codec() -> MavCodec:
    return MavCodec(255, 190)


def _roundtrip(codec: MavCodec, msg):
    [decoded] = MavCodec(1, 1).feed(codec.encode(msg))
    return decoded


class TestSetpointBuilders:
    def test_that_a_world_velocity_up_and_east_becomes_ned_down_negative_and_east(self, codec) -> None:
        m = _roundtrip(codec, velocity_enu_msg(codec.mav, Target(1, 1), 1234, [2.0, 0.0, 1.0]))
        assert (m.vx, m.vy, m.vz) == pytest.approx((0.0, 2.0, -1.0))
        assert (m.type_mask, m.coordinate_frame, m.time_boot_ms) == (MASK_VELOCITY_ONLY, 1, 1234)

    def test_that_a_yaw_rate_ccw_becomes_a_negative_ned_yaw_rate(self, codec) -> None:
        m = _roundtrip(codec, velocity_enu_msg(codec.mav, Target(), 0, [0, 0, 0], yaw_rate_rad_s=0.3))
        assert m.type_mask == MASK_VELOCITY_YAW_RATE and m.yaw_rate == pytest.approx(-0.3)
        b = _roundtrip(codec, velocity_body_msg(codec.mav, Target(), 0, [0, 0, 0], 0.3))
        assert b.yaw_rate == pytest.approx(-0.3)

    def test_that_yaw_and_yaw_rate_together_are_refused(self, codec) -> None:
        with pytest.raises(ValueError, match="not both"):
            velocity_enu_msg(codec.mav, Target(), 0, [0, 0, 0], yaw_rad=0.0, yaw_rate_rad_s=0.0)

    @pytest.mark.parametrize("bad", [[1.0, 2.0], [0.0, math.nan, 0.0], [[1, 2, 3]] * 2])
    def test_that_bad_velocities_are_refused_naming_the_argument(self, codec, bad) -> None:
        with pytest.raises(ValueError, match="vel_enu_m_s"):
            velocity_enu_msg(codec.mav, Target(), 0, bad)

    def test_that_an_attitude_is_sent_as_the_frd_to_ned_quaternion(self, codec) -> None:
        q_enu = frames.quat_from_euler(0.1, -0.2, 0.7)
        m = _roundtrip(codec, attitude_thrust_msg(codec.mav, Target(), 0, q_enu, 0.55, [0.1, 0.2, 0.3]))
        back = frames.quat_ned_frd_to_enu_flu(np.array(m.q))
        assert np.allclose(frames.quat_to_rotation(back), frames.quat_to_rotation(q_enu), atol=1e-6)
        assert (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate) == pytest.approx((0.1, -0.2, -0.3))
        assert m.type_mask == 0 and m.thrust == pytest.approx(0.55)

    def test_that_thrust_outside_0_1_is_refused(self, codec) -> None:
        with pytest.raises(ValueError, match=r"\[0, 1\]"):
            attitude_thrust_msg(codec.mav, Target(), 0, [1, 0, 0, 0], 1.2)


class TestSetpointStream:
    def test_that_the_latest_setpoint_goes_out_at_once_then_every_period(self) -> None:
        clock = FakeClock()
        s = SetpointStream(rate_hz=10, deadman_s=0.5)
        assert s.get_timer() is None and s.handle_timer(0.0) is None
        s.update(clock(), "sp1")
        assert s.get_timer() == 0.0 and s.handle_timer(clock()) == "sp1"
        assert s.get_timer() == pytest.approx(0.1)
        assert s.handle_timer(clock.advance(0.05)) is None
        s.update(clock(), "sp2")  # a refresh does not reschedule, only replaces
        assert s.handle_timer(clock.advance(0.05)) == "sp2"
        assert s.get_timer() == pytest.approx(0.2)

    def test_that_the_dead_man_trips_once_the_setpoint_is_older_than_the_limit(self) -> None:
        s = SetpointStream(rate_hz=10, deadman_s=0.25)
        s.update(0.0, "sp")
        sent = [t for t in (0.0, 0.1, 0.2, 0.3, 0.4) if s.handle_timer(t) is not None]
        assert sent == [0.0, 0.1, 0.2] and s.tripped and s.trip_count == 1
        assert s.get_timer() is None and not s.active
        s.update(1.0, "sp")
        assert s.get_timer() == 1.0 and s.handle_timer(1.0) == "sp" and not s.tripped

    def test_that_a_stall_does_not_cause_a_burst(self) -> None:
        s = SetpointStream(rate_hz=10, deadman_s=5.0)
        s.update(0.0, "sp")
        s.handle_timer(0.0)
        s.update(0.9, "sp")
        assert s.handle_timer(0.95) == "sp"
        assert s.get_timer() == pytest.approx(1.05)

    def test_that_stop_ends_the_stream_until_the_next_update(self) -> None:
        s = SetpointStream()
        s.update(0.0, "sp")
        s.stop()
        assert s.get_timer() is None and s.handle_timer(1.0) is None


class TestPx4Modes:
    @pytest.mark.parametrize(("mode", "custom"), [
        (Px4Mode.POSCTL, 196608), (Px4Mode.OFFBOARD, 393216), (Px4Mode.AUTO_TAKEOFF, 33816576),
        (Px4Mode.AUTO_LOITER, 50593792), (Px4Mode.AUTO_LAND, 100925440), (Px4Mode.AUTO_RTL, 84148224)])
    def test_that_custom_mode_values_match_px4(self, mode: Px4Mode, custom: int) -> None:
        assert mode.custom_mode == custom and decode_px4_mode(custom) is mode

    def test_that_names_parse_in_px4_and_mavsdk_spellings(self) -> None:
        assert [Px4Mode.parse(n) for n in ("AUTO.LOITER", "hold", "Offboard", "LAND", "posctl")] == [
            Px4Mode.AUTO_LOITER, Px4Mode.AUTO_LOITER, Px4Mode.OFFBOARD, Px4Mode.AUTO_LAND, Px4Mode.POSCTL]
        with pytest.raises(ValueError, match="AUTO.LOITER"):
            Px4Mode.parse("warp")

    def test_that_unknown_custom_modes_decode_to_none(self) -> None:
        assert decode_px4_mode(0) is None and decode_px4_mode((4 << 16) | (42 << 24)) is None
        assert dialect.MAV_RESULT_DENIED == 2
