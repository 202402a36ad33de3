"""ENU/FLU <-> NED/FRD: round trips (hypothesis) and known cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aerocommon import frames as F

finite = st.floats(-1e4, 1e4, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
angle = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)
unit_quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: np.linalg.norm(q) > 0.1).map(lambda q: np.array(q) / np.linalg.norm(q))
_FAST = settings(max_examples=200, deadline=None)


def _same_rotation(a, b) -> bool:
    return bool(np.allclose(F.quat_to_rotation(a), F.quat_to_rotation(b), atol=1e-9))


def _angle_close(a: float, b: float) -> bool:
    return abs(F.wrap_pi(a - b)) < 1e-9


class TestFrames:
    @_FAST
    @given(vec3)
    def test_that_world_vectors_round_trip(self, v) -> None:
        assert np.allclose(F.ned_to_enu(F.enu_to_ned(v)), v)
        assert np.allclose(F.enu_to_ned(F.ned_to_enu(v)), v)

    @_FAST
    @given(vec3)
    def test_that_body_vectors_and_rates_round_trip(self, v) -> None:
        assert np.allclose(F.frd_to_flu(F.flu_to_frd(v)), v)
        assert np.allclose(F.rates_frd_to_flu(F.rates_flu_to_frd(v)), v)

    @_FAST
    @given(angle)
    def test_that_yaw_round_trips_modulo_2pi(self, yaw) -> None:
        assert _angle_close(F.yaw_ned_to_enu(F.yaw_enu_to_ned(yaw)), yaw)
        assert -math.pi <= F.yaw_enu_to_ned(yaw) < math.pi

    @_FAST
    @given(unit_quat)
    def test_that_quaternions_round_trip(self, q) -> None:
        assert _same_rotation(F.quat_ned_frd_to_enu_flu(F.quat_enu_flu_to_ned_frd(q)), q)
        assert np.linalg.norm(F.quat_enu_flu_to_ned_frd(q)) == pytest.approx(1.0)

    @_FAST
    @given(unit_quat, vec3)
    def test_that_a_converted_attitude_maps_converted_vectors_consistently(self, q, v_body) -> None:
        # R_ned_frd * (FLU->FRD)(v) == (ENU->NED)(R_enu_flu * v)
        lhs = F.quat_to_rotation(F.quat_enu_flu_to_ned_frd(q)) @ F.flu_to_frd(v_body)
        rhs = F.enu_to_ned(F.quat_to_rotation(q) @ v_body)
        assert np.allclose(lhs, rhs, atol=1e-6 * (1 + np.abs(v_body).max()))

    @_FAST
    @given(angle)
    def test_that_the_yaw_of_a_converted_level_attitude_is_the_converted_yaw(self, yaw) -> None:
        q_ned = F.quat_enu_flu_to_ned_frd(F.quat_from_yaw(yaw))
        assert _angle_close(F.yaw_from_quat(q_ned), F.yaw_enu_to_ned(yaw))

    @pytest.mark.parametrize(("yaw_enu_deg", "heading_ned_deg"), [
        (0, 90), (90, 0), (180, -90), (-90, 180), (45, 45), (135, -45)])
    def test_known_yaw_cases(self, yaw_enu_deg: float, heading_ned_deg: float) -> None:
        # level yaw 0 in ENU faces east = heading 90 deg in NED; facing north = heading 0
        got = math.degrees(F.yaw_enu_to_ned(math.radians(yaw_enu_deg)))
        assert F.wrap_pi(math.radians(got - heading_ned_deg)) == pytest.approx(0.0, abs=1e-9)

    def test_known_vector_cases(self) -> None:
        assert F.enu_to_ned([1.0, 2.0, 3.0]).tolist() == [2.0, 1.0, -3.0]  # 1 m east, 2 north, 3 up
        assert F.ned_to_enu([0.0, 0.0, -5.0]).tolist() == [0.0, 0.0, 5.0]  # 5 m up
        assert F.flu_to_frd([1.0, 1.0, 1.0]).tolist() == [1.0, -1.0, -1.0]  # left = -right, up = -down
        assert F.rates_flu_to_frd([0.1, 0.2, 0.3]).tolist() == [0.1, -0.2, -0.3]

    def test_known_quaternion_cases(self) -> None:
        s = math.sqrt(0.5)
        # level, facing east in ENU/FLU = level, heading 90 deg (yaw pi/2 about down) in NED/FRD
        assert _same_rotation(F.quat_enu_flu_to_ned_frd([1, 0, 0, 0]), [s, 0, 0, s])
        # level, facing north (yaw pi/2 ENU) = identity in NED/FRD
        assert _same_rotation(F.quat_enu_flu_to_ned_frd(F.quat_from_yaw(math.pi / 2)), [1, 0, 0, 0])
        # nose up 10 deg in FLU (pitch about +y left is nose-down in REP-103: -10 deg) = pitch +10 in FRD
        q_enu = F.quat_from_euler(0.0, math.radians(-10), math.pi / 2)
        roll, pitch, yaw = F.euler_from_quat(F.quat_enu_flu_to_ned_frd(q_enu))
        assert (roll, pitch, yaw) == pytest.approx((0.0, math.radians(10), 0.0), abs=1e-9)
