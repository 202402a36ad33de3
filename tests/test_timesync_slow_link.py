"""Issue 25: clocks over slow links. TIMESYNC answers with long round trips are kept with their bound
(min-RTT filter), and a camera on the companion's clock is flown with that bound or refused with the
true reason, never "no frame" when frames arrived."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gcs.flight.camera import MAX_CLOCK_ERROR_S, FlightCamera
from gcs.flight.frame_feed import FrameFeed
from gcs.link.timesync import TimesyncEstimator
from hil_sim.px4.timesync import CompanionClock, CompanionClockConfig

OFFSET_S = 812.5


def _link(est: TimesyncEstimator, clock: CompanionClock, seconds: float, up_s: float, down_s: float, *,
          loss: float, jitter_s: float, seed: int) -> None:
    """Requests at 10 Hz over a link with latency, jitter and loss both ways."""
    rng = np.random.default_rng(seed)
    for k in range(int(seconds * 10)):
        if rng.random() < loss or rng.random() < loss:
            continue
        t = 1.0 + 0.1 * k
        up = up_s + float(rng.uniform(0.0, jitter_s))
        down = down_s + float(rng.uniform(0.0, jitter_s))
        est.on_response(round(t * 1e9), clock.ns(t - up), clock.ns(t + down))


def _error_s(est: TimesyncEstimator, clock: CompanionClock, t_s: float) -> float:
    return abs(est.to_vehicle_us(clock.us(t_s)) * 1e-6 - t_s)


class TestMinRttFilter:
    def test_that_a_radio_link_of_120_ms_each_way_is_synced_within_its_bound(self) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=OFFSET_S))
        est = TimesyncEstimator()
        _link(est, clock, 3.0, 0.12, 0.12, loss=0.1, jitter_s=0.01, seed=3)
        assert est.ready and est.rejected == 0  # the old 100 ms cut dropped every one of them
        assert 0.12 <= est.error_bound_s < MAX_CLOCK_ERROR_S  # half the round trip: the truth of such a link
        assert est.rtt_min_s == pytest.approx(0.24, abs=0.01)
        for t in (2.0, 4.0, 4.5):
            assert _error_s(est, clock, t) <= est.error_bound_s

    def test_that_queued_answers_do_not_move_the_estimate(self) -> None:
        """An asymmetric queue (an answer held 0.6 s on the way back) would pull a plain mean by 0.3 s."""
        clock = CompanionClock(CompanionClockConfig(offset_s=OFFSET_S))
        est = TimesyncEstimator()
        _link(est, clock, 2.0, 0.01, 0.01, loss=0.0, jitter_s=0.004, seed=4)
        clean = est.to_vehicle_us(clock.us(3.0))
        for k in range(10):
            t = 3.05 + 0.1 * k
            est.on_response(round(t * 1e9), clock.ns(t - 0.01), clock.ns(t + 0.6))
        assert est.samples == 30 and est.used <= 20  # kept, but not fitted
        assert abs(est.to_vehicle_us(clock.us(3.0)) - clean) < 2_000
        assert est.error_bound_s < 0.02

    def test_that_only_stale_answers_are_dropped(self) -> None:
        clock = CompanionClock()
        est = TimesyncEstimator(max_rtt_s=2.0)
        assert not est.on_response(round(5e9), clock.ns(4.0), clock.ns(6.5))  # 2.5 s round trip: stale
        assert est.on_response(round(5e9), clock.ns(4.4), clock.ns(5.6))  # 1.2 s: kept with +-0.6 s
        assert est.rejected == 1 and est.error_bound_s == pytest.approx(0.6, abs=1e-6)
        with pytest.raises(ValueError, match="near_min_rtt"):
            TimesyncEstimator(near_min_rtt=0.5)


class _Source:
    time_base = "companion"
    streaming = True


def _camera(tmp_path: Path, est: TimesyncEstimator, received: int) -> FlightCamera:
    mission = SimpleNamespace(camera=SimpleNamespace(source="sim", required=False), sim=None)
    cam = FlightCamera(mission, None, tmp_path)  # type: ignore[arg-type]
    feed = FrameFeed(_Source(), est)  # type: ignore[arg-type]
    feed.received = feed.unsynced = received
    cam.feed = feed
    cam.timesync = SimpleNamespace(estimator=est, sent=30)  # type: ignore[assignment]
    return cam


class TestCameraVerdict:
    def test_that_a_too_slow_link_is_refused_with_the_round_trip_and_the_bound(self, tmp_path: Path) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=OFFSET_S))
        est = TimesyncEstimator()
        _link(est, clock, 3.0, 0.25, 0.25, loss=0.1, jitter_s=0.0, seed=5)
        why = _camera(tmp_path, est, 40).refusal()
        assert why is not None and "no frame" not in why
        assert why.startswith("TIMESYNC round trip 500 ms: the camera clock is known to +-250 ms, limit 150 ms")
        assert why.endswith("run the GCS on the companion computer")

    def test_that_frames_without_any_answer_are_named_as_frames(self, tmp_path: Path) -> None:
        est = TimesyncEstimator()
        est.on_response(round(9e9), 0, round(9e9))  # one stale answer (9 s)
        why = _camera(tmp_path, est, 83).refusal()
        assert why is not None and "83 frames arrived" in why and "0 of 4 usable answers" in why
        assert "1 answers dropped with a round trip over 2 s" in why

    def test_that_a_120_ms_link_may_fly(self, tmp_path: Path) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=OFFSET_S))
        est = TimesyncEstimator()
        _link(est, clock, 3.0, 0.12, 0.12, loss=0.1, jitter_s=0.0, seed=6)
        assert _camera(tmp_path, est, 20).refusal() is None
        assert _camera(tmp_path, TimesyncEstimator(), 0).refusal() is None  # no frame: the runner's verdict
