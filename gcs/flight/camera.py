"""The camera side of one flight: which source, one clock (TIMESYNC), recording and the detection log.

`FlightCamera` is what `gcs.flight.flight.Flight` holds for its camera. It

* resolves the source: `--camera` if given, else the mission's `camera.source`, default `sim`
  (`sim` | `none` | `realsense[:SERIAL]` | `replay:DIR`, `gcs.perception.parse_camera`);
* runs TIMESYNC against the autopilot (`gcs.link.timesync`): the companion's clock is the host's monotonic
  clock, or the embedded simulator's simulated companion clock; frames of a source on the companion's
  clock are put on vehicle time through it (`FrameFeed`);
* decides what preflight says: no camera is fine unless the mission has `camera.required: true`; a
  camera that was asked for (realsense, replay) but cannot open fails preflight, naming why;
* feeds frames to the runner, writes `detections.csv` and, with `--record-camera`, `camera/`
  (`gcs.perception.recording`), so `aerograsp replay LOG_DIR` can re-run perception on the flight.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Awaitable, Callable, Sequence
from pathlib import Path
from typing import Any

from gcs.flight.embedded import EmbeddedSim
from gcs.flight.frame_feed import FrameFeed
from gcs.link.timesync import TimesyncClient, monotonic_ns
from gcs.perception import (
    CameraRecorder,
    CameraSourceError,
    DetectionLog,
    FrameSourceConfig,
    make_frame_source,
    parse_camera,
)

__all__ = ["FlightCamera", "camera_spec"]

log = logging.getLogger(__name__)


def camera_spec(args: Any, mission: Any) -> str:
    """The camera text in force: `--camera`, else the mission's `camera.source`, else `sim`."""
    given = getattr(args, "camera", None)
    if given:
        return str(given)
    return str(getattr(mission.camera, "source", "sim") or "sim")


class FlightCamera:
    """Source, feed, clock, recorder and detection log of one flight."""

    def __init__(self, mission: Any, args: Any, log_dir: Path) -> None:
        self.m = mission
        self.spec = camera_spec(args, mission)
        self.cfg = parse_camera(self.spec)
        self.required = bool(getattr(mission.camera, "required", False))
        self.log_dir = log_dir
        self.record = bool(getattr(args, "record_camera", False))
        self.feed: FrameFeed | None = None
        self.timesync: TimesyncClient | None = None
        self.error: str | None = None  # why the camera that was asked for is not there
        self.recorder: CameraRecorder | None = None
        self.detections: DetectionLog | None = None
        self._sync_task: asyncio.Task[None] | None = None

    @property
    def source_name(self) -> str:
        """What the summary's `camera_source` says."""
        if self.cfg.kind == "none" or (self.feed is not None and self.error is None):
            return self.cfg.kind
        return f"none ({self.cfg.kind} failed)"

    def _source_config(self, sim: EmbeddedSim | None, embedded: bool) -> FrameSourceConfig | None:
        if self.cfg.kind != "sim":
            return self.cfg
        if sim is not None:
            port = sim.camera_port
            # the embedded simulator stamps frames with its simulated companion clock
            return None if port is None else FrameSourceConfig(kind="sim", port=port, time_base="companion")
        if not embedded and self.m.sim is not None:
            # a separately started bundled simulator: its stream on the default local port, on vehicle time
            return FrameSourceConfig(kind="sim", connect_timeout_s=1.0)
        return None

    async def open(self, conn: Any, sim: EmbeddedSim | None, *, embedded: bool, lockstep: bool) -> None:
        """Start TIMESYNC and build the source (an optional sim stream that does not answer is skipped)."""
        companion = getattr(sim, "companion_ns", None) if sim is not None else None
        self.timesync = TimesyncClient(conn, local_ns=companion if companion is not None else monotonic_ns,
                                       deferred=lockstep)
        if not lockstep:
            self._sync_task = asyncio.create_task(self.timesync.run(), name="timesync")
        if self.cfg.kind == "none":
            return
        cfg = self._source_config(sim, embedded)
        if cfg is None:
            return
        try:
            source = make_frame_source(cfg)
            if cfg.kind == "sim" and not embedded:  # optional: fly without a camera if nothing answers
                await source.start()
        except CameraSourceError as exc:
            if cfg.kind == "sim":
                log.warning("no camera: %s", exc)
            else:
                self.error = str(exc)
            return
        self.feed = FrameFeed(source, self.timesync.estimator)
        self.detections = DetectionLog(self.log_dir / "detections.csv")
        if self.record:
            self.recorder = CameraRecorder(self.log_dir / "camera")

    def poll(self) -> None:
        """Lockstep: a TIMESYNC request when one is due on the companion's clock."""
        if self.timesync is not None and self._sync_task is None:
            with contextlib.suppress(Exception):
                self.timesync.poll()

    @property
    def synced(self) -> bool:
        return self.timesync is not None and self.timesync.estimator.ready

    async def preflight(self, advance: Callable[[float], Awaitable[None]] | None, t0_s: float, *,
                        embedded: bool) -> bool | None:
        """Wait for TIMESYNC and the first frame (lockstep: by granting vehicle time with `advance`).

        Returns the report's `camera_ok`: None without a camera that was asked for, else whether
        a frame arrived (and, for a companion-clock source, the clock is synced).
        """
        step = 0

        async def wait() -> None:
            nonlocal step
            step += 1
            if advance is not None:
                await advance(t0_s + 0.05 * step)
            else:
                await asyncio.sleep(0.05)

        while not self.synced and step < 40:
            await wait()
        if self.feed is None:
            if self.cfg.kind == "sim" and embedded:
                return False  # the embedded simulator has no camera stream
            return False if self.required or self.error is not None else None
        try:
            await self.feed.source.start()
        except CameraSourceError as exc:
            self.error = str(exc)
            return False
        start = step
        while step - start < 40 and not self.feed.has_frames:
            await wait()
        return self.feed.has_frames

    def refusal(self) -> str | None:
        """Why preflight must fail for the camera (None: it may go on)."""
        if self.error is not None:
            return f"camera {self.spec}: {self.error}"
        if self.feed is None and self.required:
            return f"camera.required is true but the camera is {self.source_name!r}"
        return None

    def on_frames(self, runner: Any, view: Any = None) -> None:
        """Feed the frames that arrived to the runner (and the log, the recording, the live view)."""
        if self.feed is None:
            return
        for frame in self.feed.take():
            if self.recorder is not None:
                self.recorder.write(frame, self.feed.source_stamps.pop(frame.seq, frame.t_us))
            records = runner.on_frame(frame)
            if self.detections is not None:
                p = runner.perception
                self.detections.write(records, p.estimate_enu_m, p.confirmed)
            if view is not None:
                view.frame(frame, records)

    def on_pose(self, runner: Any, t_s: float, pos: Sequence[float], q_wxyz: Sequence[float]) -> None:
        """Note the pose the runner is about to feed perception (recording only)."""
        if self.recorder is not None and not runner.fsm.terminal:
            self.recorder.add_pose(t_s, pos, q_wxyz)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"camera_source": self.source_name}
        if self.error is not None:
            out["camera_error"] = self.error
        if self.timesync is not None:
            out["timesync"] = self.timesync.estimator.summary()
        if self.feed is not None:
            out["camera_frames_unsynced"] = self.feed.unsynced
            rejected = getattr(self.feed.source, "frames_rejected", None)  # stream client: bad wire frames
            if rejected is not None:
                out["camera_frames_rejected"] = int(rejected)
        if self.recorder is not None:
            out["camera_frames_recorded"] = self.recorder.frames_written
        return out

    async def close(self) -> None:
        if self._sync_task is not None:
            self._sync_task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._sync_task
        if self.timesync is not None:
            self.timesync.close()
        if self.feed is not None:
            with contextlib.suppress(Exception):
                await self.feed.source.aclose()
        for out in (self.recorder, self.detections):
            if out is not None:
                out.close()
