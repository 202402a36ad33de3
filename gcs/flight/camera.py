"""The camera side of one flight: which source, one clock (TIMESYNC), recording and the detection log.

`FlightCamera` is what `gcs.flight.flight.Flight` holds for its camera. It

* resolves the source: `--camera` if given, else the mission's `camera.source`, default `sim`
  (`sim` | `none` | `realsense[:SERIAL]` | `replay:DIR`, `gcs.perception.parse_camera`);
* runs TIMESYNC against the autopilot (`gcs.link.timesync`): the companion's clock is the host's monotonic
  clock, or the embedded simulator's simulated companion clock; frames of a source on the companion's
  clock are put on vehicle time through it (`FrameFeed`);
* decides what preflight says: no camera is fine unless the mission has `camera.required: true`; a
  camera that was asked for (realsense, replay) but cannot open fails preflight, naming why;
* hands the frames that arrived to the tick's inputs (`take_frames`), streams only while the planner
  wants frames (`want`), and observes each tick's output: `detections.csv` and, with `--record-camera`,
  `camera/` (`gcs.perception.recording`), so `aerograsp replay LOG_DIR` can re-run perception on the flight.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from gcs.flight.embedded import EmbeddedSim
from gcs.flight.frame_feed import FrameFeed
from gcs.link import MavConnection
from gcs.link.timesync import TimesyncClient, monotonic_ns
from gcs.mission.schema import Mission
from gcs.perception import (
    CameraFrame,
    CameraRecorder,
    CameraSourceError,
    DetectionLog,
    FrameSourceConfig,
    make_frame_source,
    parse_camera,
)
from gcs.perception.sources import SimCameraSource
from gcs.planner.tick import TickOutput

__all__ = ["MAX_CLOCK_ERROR_S", "FlightCamera", "camera_spec"]

log = logging.getLogger(__name__)

# largest TIMESYNC error bound a companion-clock camera is flown with [s]: the look hover drifts below
# 0.1 m/s and turns below 0.2 rad/s, so 0.15 s is < 1.5 cm and < 0.03 rad of pose error (docs/deviations.md)
MAX_CLOCK_ERROR_S = 0.15


def camera_spec(given: str | None, mission: Mission) -> str:
    """The camera text in force: `--camera` (`given`), else the mission's `camera.source`, else `sim`."""
    if given:
        return given
    return mission.camera.source or "sim"


class FlightCamera:
    """Source, feed, clock, recorder and detection log of one flight.

    Args:
        mission: the mission (its `camera:` and whether it has a `sim:` world).
        spec: `--camera` (None: the mission's `camera.source`).
        log_dir: where `detections.csv` and the recording go.
        record: `--record-camera`.
    """

    def __init__(self, mission: Mission, spec: str | None, log_dir: Path, *, record: bool = False) -> None:
        self.m = mission
        self.spec = camera_spec(spec, mission)
        self.cfg = parse_camera(self.spec)
        self.required = mission.camera.required
        self.log_dir = log_dir
        self.record = record
        self.feed: FrameFeed | None = None
        self.timesync: TimesyncClient | None = None
        self.error: str | None = None  # why the camera that was asked for is not there
        self.recorder: CameraRecorder | None = None
        self.detections: DetectionLog | None = None
        self._sync_task: asyncio.Task[None] | None = None
        self._frames_seen = 0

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

    async def open(self, conn: MavConnection, sim: EmbeddedSim | None, *, embedded: bool, lockstep: bool) -> None:
        """Start TIMESYNC and build the source (an optional sim stream that does not answer is skipped)."""
        self.timesync = TimesyncClient(conn, local_ns=sim.companion_ns if sim is not None else monotonic_ns,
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

    # -------------------------------------------------------------------------- the clock's side
    def poll(self) -> None:
        """Lockstep: a TIMESYNC request when one is due on the companion's clock."""
        if self.timesync is not None and self._sync_task is None:
            with contextlib.suppress(Exception):
                self.timesync.poll()

    async def wait_frames(self, count: int, timeout_s: float) -> bool:
        """Lockstep: until the feed has read the `count` frames an echo announced (no camera: at once);
        False when they did not arrive within `timeout_s`."""
        return await self.feed.wait_for(count, timeout_s) if self.feed is not None else True

    @property
    def frames_read(self) -> int:
        return self.feed.received if self.feed is not None else 0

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
        return self.clock_refusal()

    def clock_refusal(self) -> str | None:
        """Frames on the companion's clock need TIMESYNC: say what the clock is known to, never "no frame"."""
        feed, sync = self.feed, self.timesync
        if feed is None or feed.clock is None or sync is None or feed.received == 0:
            return None
        est = sync.estimator
        limit_s = MAX_CLOCK_ERROR_S
        if not est.ready:
            return (f"camera {self.spec}: {feed.received} frames arrived on the companion's clock but TIMESYNC has "
                    f"{est.samples} of {est.min_samples} usable answers ({sync.sent} requests sent, {est.rejected} "
                    f"answers dropped with a round trip over {est.max_rtt_s:g} s): the frames cannot be put on "
                    "vehicle time; check the link to the autopilot or run the GCS on the companion computer")
        if est.error_bound_s > limit_s:
            return (f"TIMESYNC round trip {est.rtt_min_s * 1e3:.0f} ms: the camera clock is known to "
                    f"+-{est.error_bound_s * 1e3:.0f} ms, limit {limit_s * 1e3:.0f} ms; "
                    "run the GCS on the companion computer")
        return None

    # ---------------------------------------------------------------------------------- per tick
    def take_frames(self) -> tuple[CameraFrame, ...]:
        """The frames read since the last call, oldest first (recorded as they are taken)."""
        if self.feed is None:
            return ()
        frames = tuple(self.feed.take())
        if self.recorder is not None:
            for frame in frames:
                self.recorder.write(frame, self.feed.source_stamps.pop(frame.seq, frame.t_us))
        return frames

    def frame_arrived(self) -> bool:
        """Whether the feed read a frame (synced or not) since the last call."""
        received = self.feed.received if self.feed is not None else 0
        arrived, self._frames_seen = received != self._frames_seen, received
        return arrived

    def observe(self, out: TickOutput) -> None:
        """The tick's perceived frames into `detections.csv`; the recording notes the pose perception got."""
        if self.detections is not None:
            for pf in out.frames:
                self.detections.write(pf.records, pf.estimate_enu_m, pf.confirmed)
        if self.recorder is not None and out.perceived is not None:
            obs = out.perceived
            self.recorder.add_pose(obs.t_s, obs.position_m, obs.q_wxyz)

    async def want(self, frames: bool) -> None:
        """Stream only while the planner wants frames (rendering costs the simulator its speed)."""
        if self.feed is not None and frames != self.feed.source.streaming:
            await (self.feed.source.start() if frames else self.feed.source.stop())

    async def stop_stream(self) -> None:
        """Stop the stream whatever the planner wants (the run ended without its reader)."""
        if self.feed is not None:
            await self.feed.source.stop()

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"camera_source": self.source_name}
        if self.error is not None:
            out["camera_error"] = self.error
        if self.timesync is not None:
            out["timesync"] = self.timesync.estimator.summary()
        if self.feed is not None:
            out["camera_frames_unsynced"] = self.feed.unsynced
            if isinstance(self.feed.source, SimCameraSource):  # the stream client: bad wire frames
                out["camera_frames_rejected"] = self.feed.source.frames_rejected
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
