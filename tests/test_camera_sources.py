"""Cameras (issue 14): RealSense configuration, alignment maths and error paths; depth units and invalid
depth; the learned HSV range; frames on the companion's clock put on vehicle time by the feed."""

from __future__ import annotations

import asyncio
import math

import cv2
import numpy as np
import pytest

from aerocommon.camera.wire import CameraFrame, Intrinsics
from gcs.flight.frame_feed import FrameFeed
from gcs.link.timesync import TimesyncEstimator
from gcs.perception import BlobConfig, BlobDetector, CameraSourceError, SimCameraSource, make_frame_source, parse_camera
from gcs.perception.calibration import learn_hsv_range
from gcs.perception.realsense import D435_MODES, align_depth_to_color, check_d435_mode, realsense_available
from gcs.perception.recording import depth_from_counts, depth_to_counts
from hil_sim.px4.timesync import CompanionClock, CompanionClockConfig
from hil_sim.server.camera_stream import CameraStreamServer

K = Intrinsics.from_fov(160, 120, 69.0, 42.0)
GREEN_RGB = (30, 190, 40)
RED_RGB = (200, 25, 30)


def _scene(seed: int, colour: tuple[int, int, int], centre: tuple[int, int] = (80, 60), r: int = 9,
           depth_m: float = 1.5) -> tuple[CameraFrame, np.ndarray]:
    """A grey noisy wall at 3 m with one coloured disc at `depth_m` (and its mask)."""
    rng = np.random.default_rng(seed)
    rgb = np.clip(rng.normal(120, 12, (K.height_px, K.width_px, 3)), 0, 255).astype(np.uint8)
    mask = np.zeros((K.height_px, K.width_px), np.uint8)
    cv2.circle(mask, centre, r, 255, -1)
    disc = np.clip(np.array(colour) + rng.normal(0, 8, (K.height_px, K.width_px, 3)), 0, 255).astype(np.uint8)
    rgb[mask > 0] = disc[mask > 0]
    depth = np.full((K.height_px, K.width_px), 3.0, np.float32)
    depth[mask > 0] = depth_m
    return CameraFrame(1000, seed, K, rgb, depth_from_counts(depth_to_counts(depth), 0.001)), mask > 0


class TestRealSense:
    def test_that_only_d435_colour_and_depth_modes_are_accepted(self) -> None:
        check_d435_mode(640, 480, 30)
        check_d435_mode(1280, 720, 15)
        for w, h, r in ((640, 480, 90), (1920, 1080, 30), (640, 480, 25)):
            with pytest.raises(CameraSourceError, match="not a D435 colour\\+depth mode"):
                check_d435_mode(w, h, r)
        assert all(30 in rates for rates in D435_MODES.values())

    @pytest.mark.skipif(realsense_available(), reason="pyrealsense2 is installed")
    def test_that_a_missing_pyrealsense2_names_the_extra(self) -> None:
        with pytest.raises(CameraSourceError, match=r"pyrealsense2.*aerograsp\[realsense\]"):
            make_frame_source(parse_camera("realsense:123456789012"))

    @pytest.mark.skipif(not realsense_available(), reason="pyrealsense2 (the realsense extra) not installed")
    async def test_that_without_a_device_start_says_so(self) -> None:
        src = make_frame_source(parse_camera("realsense:123456789012"))
        with pytest.raises(CameraSourceError, match="no RealSense device connected|no device with serial"):
            await src.start()
        assert not src.streaming

    def test_that_alignment_with_identical_cameras_keeps_the_depth(self) -> None:
        frame, _ = _scene(1, GREEN_RGB)
        out = align_depth_to_color(frame.depth_m, K, K, np.eye(3), np.zeros(3))
        assert np.allclose(out, frame.depth_m)

    def test_that_alignment_shifts_by_the_baseline_and_keeps_the_nearest(self) -> None:
        # a flat wall at 2 m seen by a depth camera 50 mm left of colour: shift fx * b / z pixels
        depth = np.full((K.height_px, K.width_px), 2.0, np.float32)
        depth[50:70, 70:90] = 1.0  # a near square in front of the wall
        t = np.array([-0.05, 0.0, 0.0])
        out = align_depth_to_color(depth, K, K, np.eye(3), t)
        shift_far, shift_near = K.fx_px * 0.05 / 2.0, K.fx_px * 0.05 / 1.0
        u_near = 80 - shift_near
        assert out[60, round(u_near)] == pytest.approx(1.0)  # the near square moved by fx*b/z
        assert out[60, 10] == pytest.approx(2.0)  # the wall, moved less, fills behind
        assert np.count_nonzero(out[:, K.width_px - 1] == 0) == K.height_px  # nothing reaches the last column
        assert shift_far < shift_near  # parallax: nearer moves more (the occlusion test above)


class TestDepth:
    def test_that_zeros_holes_and_saturated_pixels_do_not_count(self) -> None:
        frame, mask = _scene(2, GREEN_RGB, depth_m=1.5)
        depth = frame.depth_m.copy()
        ys, xs = np.nonzero(mask)
        depth[ys[::3], xs[::3]] = 0.0  # holes: no return
        depth[ys[1::5], xs[1::5]] = depth_from_counts(np.array([65535], np.uint16), 0.001)[0]  # saturated
        depth[ys[2::7], xs[2::7]] = np.nan
        det = BlobDetector(BlobConfig(target_diameter_m=0.2, target_height_m=0.2))
        blobs = det.detect(CameraFrame(1, 1, K, frame.rgb, depth))
        assert len(blobs) == 1 and blobs[0].depth_m == pytest.approx(1.5, abs=0.002)

    def test_that_a_blob_without_valid_depth_is_rejected(self) -> None:
        frame, mask = _scene(3, GREEN_RGB)
        depth = frame.depth_m.copy()
        depth[mask] = 0.0
        blobs = BlobDetector(BlobConfig(target_diameter_m=0.2, target_height_m=0.2)).detect(
            CameraFrame(1, 1, K, frame.rgb, depth))
        assert len(blobs) == 1 and not blobs[0].accepted and blobs[0].reject_reason == "no valid depth"
        assert math.isnan(blobs[0].depth_m)

    def test_that_depth_counts_are_millimetres_and_invalid_is_zero(self) -> None:
        d = np.array([[0.0, 1.2345, np.nan, 70.0, -1.0]], np.float32)
        counts = depth_to_counts(d)
        assert counts.tolist() == [[0, 1234, 0, 65535, 0]] or counts.tolist() == [[0, 1235, 0, 65535, 0]]
        assert depth_from_counts(counts, 0.001)[0, 1] == pytest.approx(1.2345, abs=0.0006)


class TestHsvCalibration:
    @pytest.mark.parametrize("colour", [GREEN_RGB, RED_RGB])
    def test_that_a_range_learned_from_labelled_frames_finds_the_blob_in_a_new_one(
            self, colour: tuple[int, int, int]) -> None:
        frames = [_scene(10 + k, colour, centre=(40 + 30 * k, 50 + 5 * k)) for k in range(3)]
        cal = learn_hsv_range([f.rgb for f, _ in frames], [m for _, m in frames])
        assert cal.inlier_fraction > 0.95 and cal.background_fraction < 0.001
        if colour == RED_RGB:
            assert cal.hsv_low[0] > cal.hsv_high[0]  # red wraps around hue 0
        cfg = cal.blob_config(BlobConfig(target_diameter_m=0.2, target_height_m=0.2))
        new, _ = _scene(99, colour, centre=(110, 70))
        blobs = BlobDetector(cfg).detect(new)
        assert len(blobs) == 1 and blobs[0].accepted
        assert abs(blobs[0].u_px - 110) <= 1.0 and abs(blobs[0].v_px - 70) <= 1.0

    def test_that_bad_labels_are_refused(self) -> None:
        frame, mask = _scene(4, GREEN_RGB)
        with pytest.raises(ValueError, match="label no pixel"):
            learn_hsv_range([frame.rgb], [np.zeros_like(mask)])
        with pytest.raises(ValueError, match="as many masks"):
            learn_hsv_range([frame.rgb], [])


async def test_that_companion_clock_frames_reach_the_runner_on_vehicle_time() -> None:
    """The simulator's stream stamps with its companion clock; the feed maps stamps through TIMESYNC."""
    clock = CompanionClock(CompanionClockConfig(offset_s=500.0, drift_ppm=200.0))
    est = TimesyncEstimator(min_samples=3)
    for t in (1.0, 1.05, 1.1):
        est.on_response(round(t * 1e9), clock.ns(t - 0.001), clock.ns(t + 0.001))
    async with CameraStreamServer(port=0) as server:
        src = make_frame_source(parse_camera("sim").model_copy(update={"port": server.port,
                                                                      "time_base": "companion"}))
        assert isinstance(src, SimCameraSource) and src.time_base == "companion"
        feed = FrameFeed(src, est)
        await src.start()
        task = asyncio.create_task(feed.run())
        async with asyncio.timeout(5.0):
            while not server.wants_frames():
                await asyncio.sleep(0.002)
        frame, _ = _scene(5, GREEN_RGB)
        for k, t in enumerate((1.2, 1.3)):
            await server.send(CameraFrame(clock.us(t), k, K, frame.rgb, frame.depth_m))
        await feed.wait_for(2, 5.0)
        frames = feed.take()
        task.cancel()
        await src.aclose()
    assert [f.t_us for f in frames] == [pytest.approx(1_200_000, abs=5), pytest.approx(1_300_000, abs=5)]
    assert feed.source_stamps[0] == clock.us(1.2)
