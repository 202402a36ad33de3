"""Perception on frames rendered by the simulator's camera (pybullet DIRECT, real OpenCV).

The payload is a green cylinder (6 cm x 6 cm, the simulator's default) on the ground; the
camera is the default mount (body -y, 30 deg down) on a level vehicle placed so that the payload
is at a known range and image position. World errors are measured against the payload's true centre.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from perception_scenes import GREEN, RED, scene, tan_half, test_camera, vehicle_looking_at

from aerocommon.frames import quat_from_yaw
from gcs.perception import (
    RECORD_FIELDS,
    BlobConfig,
    BlobDetector,
    CameraExtrinsics,
    PerceptionConfig,
    PerceptionPipeline,
)
from gcs.perception.detector import REJECT_SIZE_LARGE
from hil_sim.physics.camera import CameraRenderer, camera_pose_world, load_egl_plugin

SPEC = test_camera()
BLOB = BlobConfig()


def _world_of_best(frame, pos, q, spec=SPEC):  # type: ignore[no-untyped-def]
    blobs = BlobDetector(BLOB).detect(frame)
    accepted = [b for b in blobs if b.accepted]
    if not accepted:
        return None, blobs
    return CameraExtrinsics(spec).cam_to_world(accepted[0].p_cam_m, pos, q), blobs


class TestPerceptionWorld:
    @pytest.mark.parametrize("range_m", [1.0, 2.0, 3.0])
    @pytest.mark.parametrize(
        ("yaw_rad", "u_off", "v_off"), [(0.0, 0.0, 0.0), (2.2, 0.35, 0.2), (-1.9, -0.5, -0.25)]
    )
    def test_that_the_payload_is_placed_within_3_cm_at_1_to_3_m(
        self, range_m: float, yaw_rad: float, u_off: float, v_off: float
    ) -> None:
        with scene() as s:
            true = s.payload((1.3, -0.7))
            s.camera(SPEC, seed=int(range_m * 10))
            pos, q = vehicle_looking_at(true, range_m, yaw_rad, SPEC, u_off, v_off)
            p_w, blobs = _world_of_best(s.render(pos, q), pos, q)
        assert p_w is not None, [b.reject_reason for b in blobs]
        assert np.linalg.norm(p_w - true) < 0.03

    def test_that_a_payload_cut_by_the_image_edge_is_still_detected(self) -> None:
        with scene() as s:
            true = s.payload((0.0, 0.0))
            s.camera(SPEC)
            full_pos, full_q = vehicle_looking_at(true, 2.0, 0.5, SPEC)
            full = BlobDetector(BLOB).detect(s.render(full_pos, full_q))[0]
            # The payload's centre on the right image edge: about half of it is outside.
            pos, q = vehicle_looking_at(true, 2.0, 0.5, SPEC, u_off=tan_half(SPEC.hfov_deg))
            p_w, blobs = _world_of_best(s.render(pos, q), pos, q)
        assert p_w is not None, [b.reject_reason for b in blobs]
        cut = blobs[0]
        assert cut.touches_border
        # Apparent area scales with 1/depth^2: compare at equal depth.
        assert cut.area_px * cut.depth_m**2 < 0.75 * full.area_px * full.depth_m**2
        assert np.linalg.norm(p_w - true) < 0.06  # the centroid of the visible half is off by ~r

    def test_that_a_partly_occluded_payload_is_detected_and_placed(self) -> None:
        with scene() as s:
            true = s.payload((0.5, 0.5))
            s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 2.0, 1.0, SPEC)
            clear = BlobDetector(BLOB).detect(s.render(pos, q))[0]
            # A grey post between camera and payload hiding its left part.
            to_cam = pos[:2] - true[:2]
            to_cam /= np.linalg.norm(to_cam)
            lateral = np.array([-to_cam[1], to_cam[0]])
            center = true[:2] + 0.25 * to_cam + 0.045 * lateral
            yaw = math.atan2(lateral[1], lateral[0])
            vs = p.createVisualShape(
                p.GEOM_BOX,
                halfExtents=[0.04, 0.01, 0.3],
                rgbaColor=[0.5, 0.5, 0.5, 1],
                physicsClientId=s.client,
            )
            p.createMultiBody(
                0,
                -1,
                vs,
                [center[0], center[1], 0.3],
                [0, 0, math.sin(yaw / 2), math.cos(yaw / 2)],
                physicsClientId=s.client,
            )
            p_w, blobs = _world_of_best(s.render(pos, q), pos, q)
        assert p_w is not None, [b.reject_reason for b in blobs]
        assert 0.2 * clear.area_px < blobs[0].area_px < 0.8 * clear.area_px
        assert np.linalg.norm(p_w - true) < 0.04

    def test_that_nothing_is_detected_without_the_payload(self) -> None:
        with scene() as s:
            s.box((1.0, 1.0, 0.5), (0.3, 0.3, 0.5))  # grey clutter
            s.camera(SPEC)
            pos, q = vehicle_looking_at(np.array([0.0, 0.0, 0.04]), 2.0, 0.3, SPEC)
            assert BlobDetector(BLOB).detect(s.render(pos, q)) == []

    def test_that_a_red_payload_sized_object_is_not_detected(self) -> None:
        with scene() as s:
            s.cylinder((0.0, 0.0, 0.04), rgba=RED)
            s.camera(SPEC)
            pos, q = vehicle_looking_at(np.array([0.0, 0.0, 0.04]), 1.5, 0.3, SPEC)
            assert BlobDetector(BLOB).detect(s.render(pos, q)) == []

    @pytest.mark.parametrize("range_m", [1.5, 3.0])
    def test_that_a_much_larger_green_object_is_rejected_as_too_large(self, range_m: float) -> None:
        with scene() as s:
            s.box((0.0, 0.0, 0.15), (0.2, 0.2, 0.15), GREEN)
            s.camera(SPEC)
            pos, q = vehicle_looking_at(np.array([0.0, 0.0, 0.15]), range_m, 0.3, SPEC)
            blobs = BlobDetector(BLOB).detect(s.render(pos, q))
        assert blobs, "the green box should at least be a candidate"
        assert all(not b.accepted for b in blobs)
        assert blobs[0].reject_reason == REJECT_SIZE_LARGE

    def test_that_the_payload_is_picked_among_wrong_size_and_wrong_colour_objects(self) -> None:
        with scene() as s:
            true = s.payload((0.0, 0.0))
            s.box((-0.2, 0.7, 0.2), (0.2, 0.2, 0.2), GREEN)
            s.cylinder((0.2, -0.4, 0.04), rgba=RED)
            s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 2.5, -math.pi / 2, SPEC)  # vehicle east of it, camera west
            p_w, blobs = _world_of_best(s.render(pos, q), pos, q)
        assert p_w is not None, [b.reject_reason for b in blobs]
        assert [b.reject_reason for b in blobs] == [None, REJECT_SIZE_LARGE]
        assert np.linalg.norm(p_w - true) < 0.03

    def test_that_the_pipeline_converges_from_a_half_metre_wrong_prior(self) -> None:
        cfg = PerceptionConfig(camera=SPEC)
        with scene() as s:
            true = s.payload((2.0, -1.0))
            s.camera(SPEC, seed=3)
            prior = true + np.array([0.4, -0.3, 0.0])  # 0.5 m off
            pipe = PerceptionPipeline(cfg, prior_enu_m=prior)
            # Fly past the payload at 0.5 m/s, telemetry at 50 Hz, frames at 10 Hz in between.
            start, _ = vehicle_looking_at(true, 2.5, 0.0, SPEC, u_off=-0.4)
            for k in range(60):
                t_s = 0.02 * k
                pos = start + np.array([0.5 * t_s, 0.0, 0.0])
                pipe.add_pose(t_s, pos, quat_from_yaw(0.0))
                if k % 5 == 4:  # the frame is 10 ms older than the pose just received
                    t_frame = t_s - 0.01
                    cam_body = start + np.array([0.5 * t_frame, 0.0, 0.0])
                    frame = s.render(cam_body, quat_from_yaw(0.0), t_us=round(t_frame * 1e6))
                    records = pipe.process(frame)
                    assert len(records) == 1
        assert pipe.c_lock == 1
        assert pipe.confirmed
        assert np.linalg.norm(pipe.estimate_enu_m - true) < 0.02
        assert np.linalg.norm(prior - true) > 0.45


def test_that_the_egl_renderer_draws_the_same_payload_where_it_loads() -> None:
    cid = p.connect(p.DIRECT)
    try:
        if not load_egl_plugin(cid):
            pytest.skip("pybullet's eglRenderer plugin does not load here")
        spec = test_camera(width_px=160, height_px=120, renderer="egl")
        cam = CameraRenderer(cid, spec)
        vs = p.createVisualShape(
            p.GEOM_CYLINDER, radius=0.03, length=0.08, rgbaColor=GREEN, physicsClientId=cid
        )
        true = np.array([0.0, 0.0, 0.04])
        p.createMultiBody(0, -1, vs, true.tolist(), physicsClientId=cid)
        pos, q = vehicle_looking_at(true, 1.0, 0.0, spec)
        frame = cam.render(*camera_pose_world(pos, q, spec), t_us=5)
        assert cam.renderer_name == "egl"
        p_w, blobs = _world_of_best(frame, pos, q, spec)
    finally:
        p.disconnect(cid)
    assert p_w is not None, [b.reject_reason for b in blobs]
    assert np.linalg.norm(p_w - true) < 0.03


class TestPerceptionPipelineRecords:
    def test_that_a_frame_without_a_telemetry_pose_is_logged_and_not_used(self) -> None:
        with scene() as s:
            true = s.payload((0.0, 0.0))
            s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 2.0, 0.0, SPEC)
            pipe = PerceptionPipeline(PerceptionConfig(camera=SPEC), prior_enu_m=true)
            pipe.add_pose(5.0, pos, q)
            records = pipe.process(s.render(pos, q, t_us=2_000_000))  # 3 s before the first pose
        assert [(r.accepted, r.reason) for r in records] == [(False, "no pose")]
        assert records[0].area_px > 0 and math.isnan(records[0].x_m)
        assert pipe.tracker.accepted_count == 0

    def test_that_records_carry_pixel_depth_and_world_position_as_flat_rows(self) -> None:
        with scene() as s:
            true = s.payload((0.0, 0.0))
            s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 2.0, 0.0, SPEC, u_off=0.2)
            pipe = PerceptionPipeline(PerceptionConfig(camera=SPEC))
            pipe.add_pose(0.0, pos, q)
            pipe.add_pose(0.1, pos, q)
            frame = s.render(pos, q, t_us=50_000)
            rec = pipe.process(frame)[0]
            empty = pipe.process(s.render(pos, quat_from_yaw(math.pi), t_us=60_000))  # looking away
        row = rec.as_row()
        assert set(row) == set(RECORD_FIELDS)
        assert row["accepted"] and row["reason"] == "" and row["seq"] == frame.seq
        assert row["t_s"] == pytest.approx(0.05)
        assert row["u_px"] == pytest.approx(SPEC.width_px / 2 + 0.2 * SPEC.fx_px, abs=3.0)
        assert abs(row["depth_m"] - 2.0) < 0.1
        assert np.linalg.norm(np.array([row["x_m"], row["y_m"], row["z_m"]]) - true) < 0.03
        assert [(r.accepted, r.reason) for r in empty] == [(False, "no blob")]

    def test_that_a_red_payload_is_found_with_a_hue_range_wrapping_through_zero(self) -> None:
        red_blob = BlobConfig(hsv_low=(170, 100, 40), hsv_high=(8, 255, 255))
        with scene() as s:
            s.payload((0.5, 0.5))  # green: must not be found
            true = np.array([0.0, 0.0, 0.04])
            s.cylinder(tuple(true), rgba=RED)
            s.camera(SPEC)
            pos, q = vehicle_looking_at(true, 1.5, 0.3, SPEC)
            blobs = BlobDetector(red_blob).detect(s.render(pos, q))
        accepted = [b for b in blobs if b.accepted]
        assert len(accepted) == 1
        p_w = CameraExtrinsics(SPEC).cam_to_world(accepted[0].p_cam_m, pos, q)
        assert np.linalg.norm(p_w - true) < 0.03


class TestCoarseSearch:
    @pytest.mark.parametrize(("range_m", "u_off"), [(1.0, 0.0), (3.0, 0.3), (2.0, tan_half(69.0))])
    def test_that_the_half_resolution_search_finds_the_same_blobs_as_a_full_pass(
        self, range_m: float, u_off: float
    ) -> None:
        spec = test_camera(width_px=640, height_px=480)
        with scene() as s:
            true = s.payload((0.0, 0.0))
            s.box((0.5, -0.6, 0.2), (0.2, 0.2, 0.2), GREEN)
            s.camera(spec)
            pos, q = vehicle_looking_at(true, range_m, 0.0, spec, u_off=u_off)
            frame = s.render(pos, q)
        coarse = BlobDetector(BlobConfig(search_max_width_px=400)).detect(frame)
        full = BlobDetector(BlobConfig(search_max_width_px=0)).detect(frame)
        assert coarse and [(b.bbox_px, b.area_px, b.reject_reason) for b in coarse] == [
            (b.bbox_px, b.area_px, b.reject_reason) for b in full
        ]
        assert coarse[0].accepted
        p_w = CameraExtrinsics(spec).cam_to_world(coarse[0].p_cam_m, pos, q)
        assert np.linalg.norm(p_w - true) < (0.03 if u_off < 0.5 else 0.06)
