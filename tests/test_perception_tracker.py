"""Tracker (c_lock hysteresis, convergence, outliers), pose interpolation and the camera transform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from aerocommon.frames import quat_from_euler, quat_from_yaw, quat_to_rotation, yaw_from_quat
from gcs.perception import (
    BlobConfig,
    CameraConfig,
    CameraExtrinsics,
    PayloadTracker,
    PoseBuffer,
    PoseUnavailableError,
    TrackerConfig,
)

TRUE = np.array([3.0, -2.0, 0.04])


def _noisy(rng: np.random.Generator, std_m: float = 0.01) -> np.ndarray:
    return TRUE + rng.normal(0.0, std_m, 3)


class TestPayloadTracker:
    def test_that_the_estimate_converges_from_a_half_metre_wrong_prior(self) -> None:
        rng = np.random.default_rng(1)
        prior = TRUE + np.array([0.3, 0.4, 0.0])
        tr = PayloadTracker(TrackerConfig(), prior_enu_m=prior)
        assert np.linalg.norm(tr.estimate_enu_m - TRUE) == pytest.approx(0.5)
        errors = []
        for k in range(30):
            assert tr.update(0.1 * k, _noisy(rng), range_m=2.0)
            errors.append(float(np.linalg.norm(tr.estimate_enu_m - TRUE)))
        assert errors[0] < 0.1  # the first detection already dominates the wide prior
        assert errors[-1] < 0.015
        assert tr.confirmed
        assert tr.std_m < TrackerConfig().confirm_std_m

    def test_that_it_is_not_confirmed_before_confirm_count_detections(self) -> None:
        rng = np.random.default_rng(2)
        cfg = TrackerConfig(confirm_count=5)
        tr = PayloadTracker(cfg, prior_enu_m=TRUE)
        for k in range(4):
            tr.update(0.1 * k, _noisy(rng), 1.0)
            assert not tr.confirmed
        tr.update(0.4, _noisy(rng), 1.0)
        assert tr.confirmed

    def test_that_c_lock_needs_lock_on_count_detections_and_drops_after_the_lost_timeout(self) -> None:
        rng = np.random.default_rng(3)
        cfg = TrackerConfig(lock_on_count=3, lost_timeout_s=1.0)
        tr = PayloadTracker(cfg, prior_enu_m=TRUE)
        assert tr.c_lock == 0 and tr.get_timer() is None
        tr.update(0.0, _noisy(rng), 2.0)
        tr.update(0.1, _noisy(rng), 2.0)
        assert tr.c_lock == 0
        tr.update(0.2, _noisy(rng), 2.0)
        assert tr.c_lock == 1
        assert tr.get_timer() == pytest.approx(1.2)
        tr.handle_timer(1.19)  # a short occlusion keeps the lock
        assert tr.c_lock == 1
        tr.update(1.1, _noisy(rng), 2.0)
        assert tr.get_timer() == pytest.approx(2.1)
        tr.handle_timer(tr.get_timer())
        assert tr.c_lock == 0 and tr.get_timer() is None
        tr.update(2.5, _noisy(rng), 2.0)  # one detection after loss is not enough to re-lock
        assert tr.c_lock == 0

    def test_that_a_lock_on_streak_broken_by_an_outlier_starts_over(self) -> None:
        rng = np.random.default_rng(4)
        tr = PayloadTracker(TrackerConfig(lock_on_count=2), prior_enu_m=TRUE)
        tr.update(0.0, _noisy(rng), 2.0)
        assert not tr.update(0.1, TRUE + np.array([0.0, 5.0, 0.0]), 2.0)
        tr.update(0.2, _noisy(rng), 2.0)
        assert tr.c_lock == 0
        tr.update(0.3, _noisy(rng), 2.0)
        assert tr.c_lock == 1

    def test_that_outliers_are_rejected_without_moving_the_estimate_or_dropping_the_lock(self) -> None:
        rng = np.random.default_rng(5)
        tr = PayloadTracker(TrackerConfig(), prior_enu_m=TRUE + 0.2)
        for k in range(20):
            tr.update(0.1 * k, _noisy(rng), 2.0)
        before = tr.estimate_enu_m
        for k, offset in enumerate([(0.3, 0, 0), (0, -0.5, 0), (0.2, 0.2, 0.2)]):
            assert not tr.update(2.0 + 0.1 * k, TRUE + np.array(offset), 2.0)
        assert np.allclose(tr.estimate_enu_m, before)
        assert tr.c_lock == 1

    def test_that_consistent_rejected_detections_restart_the_filter(self) -> None:
        rng = np.random.default_rng(6)
        cfg = TrackerConfig(reacquire_count=6, prior_std_m=0.1)
        far_prior = TRUE + np.array([1.5, 0.0, 0.0])  # well outside the gate of a 0.1 m prior
        tr = PayloadTracker(cfg, prior_enu_m=far_prior)
        results = [tr.update(0.1 * k, _noisy(rng, 0.005), 2.0) for k in range(6)]
        assert results == [False] * 5 + [True]
        assert np.linalg.norm(tr.estimate_enu_m - TRUE) < 0.02

    def test_that_without_a_prior_the_first_detection_starts_the_filter(self) -> None:
        tr = PayloadTracker(TrackerConfig())
        assert tr.estimate_enu_m is None
        assert tr.update(0.0, TRUE, 1.0)
        assert np.allclose(tr.estimate_enu_m, TRUE)


class TestPoseBuffer:
    def test_that_position_and_yaw_are_interpolated_between_samples(self) -> None:
        buf = PoseBuffer(max_gap_s=0.2)
        buf.add(1.0, [0.0, 0.0, 1.0], quat_from_yaw(0.0))
        buf.add(1.1, [1.0, 2.0, 1.0], quat_from_yaw(1.0))
        pos, q = buf.at(1.025)
        assert np.allclose(pos, [0.25, 0.5, 1.0])
        assert yaw_from_quat(q) == pytest.approx(0.25)

    def test_that_yaw_interpolates_the_short_way_across_pi(self) -> None:
        buf = PoseBuffer()
        buf.add(0.0, [0, 0, 0], quat_from_yaw(math.pi - 0.1))
        buf.add(0.1, [0, 0, 0], quat_from_yaw(-math.pi + 0.1))
        _, q = buf.at(0.05)
        assert abs(abs(yaw_from_quat(q)) - math.pi) < 1e-9

    def test_that_times_outside_the_buffer_or_in_a_gap_have_no_pose(self) -> None:
        buf = PoseBuffer(max_gap_s=0.2)
        with pytest.raises(PoseUnavailableError, match="no telemetry"):
            buf.at(0.0)
        buf.add(1.0, [0, 0, 0], quat_from_yaw(0.0))
        buf.add(2.0, [0, 0, 0], quat_from_yaw(0.0))
        with pytest.raises(PoseUnavailableError, match="older than the buffer"):
            buf.at(0.5)
        with pytest.raises(PoseUnavailableError, match="gap"):
            buf.at(1.5)
        assert np.allclose(buf.at(2.15)[0], 0.0)  # short hold after the last sample
        with pytest.raises(PoseUnavailableError, match="older"):
            buf.at(2.5)


class TestCameraExtrinsics:
    def test_that_the_default_mount_looks_right_and_down(self) -> None:
        ext = CameraExtrinsics(CameraConfig())
        axis_body = ext.r_body_cam[:, 2]
        assert np.allclose(axis_body, [0.0, -math.cos(math.radians(30)), -math.sin(math.radians(30))])
        assert np.allclose(ext.r_body_cam[:, 0], [-1.0, 0.0, 0.0])  # image x is body -x

    def test_that_world_to_cam_inverts_cam_to_world_for_a_tilted_vehicle(self) -> None:
        ext = CameraExtrinsics(CameraConfig(mount_yaw_deg=-60.0, mount_pitch_down_deg=40.0))
        q = quat_from_euler(0.1, -0.2, 2.0)
        body = np.array([1.0, 2.0, 3.0])
        p_cam = np.array([0.2, -0.1, 2.5])
        p_w = ext.cam_to_world(p_cam, body, q)
        assert np.allclose(ext.world_to_cam(p_w, body, q), p_cam)
        expected = body + quat_to_rotation(q) @ (
            np.array(CameraConfig().mount_pos_body_m) + ext.r_body_cam @ p_cam
        )
        assert np.allclose(p_w, expected)


class TestPerceptionConfig:
    def test_that_hsv_bounds_out_of_range_are_rejected_with_the_bad_value(self) -> None:
        with pytest.raises(ValidationError, match=r"H bounds must lie in 0..179 \(got 10..200\)"):
            BlobConfig(hsv_low=(10, 0, 0), hsv_high=(200, 255, 255))

    def test_that_an_empty_depth_range_is_rejected(self) -> None:
        with pytest.raises(ValidationError, match="depth_max_m must be > depth_min_m"):
            CameraConfig(depth_min_m=2.0, depth_max_m=1.0)

    def test_that_unknown_keys_are_rejected(self) -> None:
        with pytest.raises(ValidationError, match="extra"):
            TrackerConfig(lock_count=3)  # type: ignore[call-arg]
