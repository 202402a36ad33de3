"""Perception benchmark: detection + deprojection per frame, and camera rendering per frame.

    .venv/bin/python benchmarks/perception.py [--frames N]

Prints two tables:
1. ms per frame of the GCS pipeline's per-frame work (HSV threshold, opening, components,
   median depth, deprojection, camera -> world, tracker update) at 320x240 and 640x480, on a
   rendered frame with the payload at 2 m and clutter; the baseline measured in the same run is
   one bare cv2.cvtColor(RGB -> HSV) of the same frame. Goal: < 3 ms at 640x480 (30 Hz with room).
2. ms per rendered frame, pybullet's EGL renderer plugin vs TinyRenderer, at both sizes, with
   the ratio TinyRenderer / EGL (the simulator's goal: <= 15 ms per 320x240 frame).
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import pybullet as p

from aerocommon.frames import camera_to_body_rotation, quat_from_yaw, quat_to_rotation
from gcs.perception import CameraConfig, PerceptionConfig, PerceptionPipeline
from hil_sim.physics.camera import CameraRenderer, camera_pose_world, load_egl_plugin, unload_egl_plugin

SIZES = ((320, 240), (424, 240), (640, 480))
_RENDER_GOAL_MS = {(424, 240): 10.0, (640, 480): 25.0}  # issue 16 goal 4: a frame on the EGL path
PAYLOAD = np.array([0.0, 0.0, 0.04])


def _world(egl: bool) -> int:
    cid = p.connect(p.DIRECT)
    if egl and not load_egl_plugin(cid):
        p.disconnect(cid)
        return -1

    def body(shape: int, pos: tuple[float, float, float], **kw: object) -> None:
        vs = p.createVisualShape(shape, physicsClientId=cid, **kw)  # type: ignore[arg-type]
        p.createMultiBody(0, -1, vs, pos, physicsClientId=cid)

    body(p.GEOM_BOX, (0, 0, -0.01), halfExtents=[20, 20, 0.01], rgbaColor=[0.35, 0.35, 0.38, 1])
    body(p.GEOM_CYLINDER, tuple(PAYLOAD), radius=0.03, length=0.08, rgbaColor=[0.1, 0.8, 0.1, 1])
    for k in range(8):  # pillars and a red box, as in a parking garage
        body(
            p.GEOM_BOX,
            (-2.0 + 0.6 * k, -1.5, 1.0),
            halfExtents=[0.15, 0.15, 1.0],
            rgbaColor=[0.6, 0.6, 0.6, 1],
        )
    body(p.GEOM_BOX, (0.8, -0.3, 0.2), halfExtents=[0.3, 0.2, 0.2], rgbaColor=[0.9, 0.2, 0.2, 1])
    return cid


def _pose(spec: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    q = quat_from_yaw(0.0)
    axis = quat_to_rotation(q) @ camera_to_body_rotation(spec.mount_yaw_deg, spec.mount_pitch_down_deg)[:, 2]
    return PAYLOAD - 2.0 * axis - quat_to_rotation(q) @ np.array(spec.mount_pos_body_m), q


def _time_ms(fn, n: int) -> float:  # type: ignore[no-untyped-def]
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def bench_detection(n: int) -> None:
    print("\nDetection + deprojection + tracking per frame (median ms; baseline: one cvtColor RGB->HSV)")
    print(f"{'size':>9} | {'pipeline ms':>11} | {'cvtColor ms':>11} | {'ratio':>6} | {'goal':>8} | accepted")
    cid = _world(egl=False)
    try:
        for w, h in SIZES:
            spec = CameraConfig(width_px=w, height_px=h, renderer="tiny")
            pos, q = _pose(spec)
            frame = CameraRenderer(cid, spec).render(*camera_pose_world(pos, q, spec), t_us=1_000_000)
            pipe = PerceptionPipeline(PerceptionConfig(camera=spec), prior_enu_m=PAYLOAD + 0.3)
            pipe.add_pose(0.9, pos, q)
            pipe.add_pose(1.1, pos, q)
            records = pipe.process(frame)
            ms = _time_ms(lambda pipe=pipe, frame=frame: pipe.process(frame), n)
            base = _time_ms(lambda frame=frame: cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2HSV), n)
            goal = "< 3 ms" if w == 640 else ""
            ok = any(r.accepted for r in records)
            print(f"{w:>4}x{h:<4} | {ms:>11.3f} | {base:>11.3f} | {ms / base:>6.1f} | {goal:>8} | {ok}")
    finally:
        p.disconnect(cid)


def bench_render(n: int) -> None:
    print("\nRendering per frame (median ms), shadows and segmentation mask off")
    print(f"{'size':>9} | {'EGL ms':>8} | {'Tiny ms':>8} | {'Tiny/EGL':>8} | {'goal (issue 16)':>15} | met")
    clients = {"egl": _world(egl=True), "tiny": _world(egl=False)}
    try:
        for w, h in SIZES:
            row = {}
            for name, cid in clients.items():
                if cid < 0:
                    row[name] = float("nan")
                    continue
                spec = CameraConfig(
                    width_px=w, height_px=h, renderer=name, rgb_noise_std=0, depth_noise_rel=0
                )
                cam = CameraRenderer(cid, spec)
                pose = camera_pose_world(*_pose(spec), spec)
                cam.render(*pose, t_us=0)  # warm-up (the EGL context, buffers)
                row[name] = _time_ms(lambda cam=cam, pose=pose: cam.render(*pose, t_us=0), max(5, n // 10))
            goal = _RENDER_GOAL_MS.get((w, h))
            met = "" if goal is None else ("yes" if row["egl"] <= goal else "no")
            print(
                f"{w:>4}x{h:<4} | {row['egl']:>8.1f} | {row['tiny']:>8.1f} | {row['tiny'] / row['egl']:>8.2f} | "
                f"{'' if goal is None else f'EGL <= {goal:g} ms':>15} | {met}"
            )
        if clients["egl"] < 0:
            print("(EGL plugin did not load on this machine)")
    finally:
        for cid in clients.values():
            if cid >= 0:
                unload_egl_plugin(cid)
                p.disconnect(cid)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200, help="timed iterations per size (default 200)")
    args = ap.parse_args()
    bench_detection(args.frames)
    bench_render(args.frames)


if __name__ == "__main__":
    main()
