"""One clock: MAVLink TIMESYNC between the companion's clock and vehicle time.

The GCS (on the companion computer) sends TIMESYNC(tc1=0, ts1=its clock [ns]); PX4 (and the bundled
simulator, `hil_sim.px4.timesync`) answers TIMESYNC(tc1=its clock [ns], ts1 echoed). Each answer gives one
sample: the vehicle read `tc1` somewhere inside the round trip [ts1, t_recv] of the companion's clock,
so `tc1` at the midpoint is off by at most half the round-trip time (RTT). `TimesyncEstimator`
(sans-IO) fits vehicle = companion * (1 + drift) + offset over a window of samples. A slow link (a
radio, 120 ms each way) gives only long round trips: they are kept, not dropped, each with its bound
(RTT / 2); as NTP's clock filter does, the fit uses the samples whose RTT is near the window's
smallest (a queued or retried message has a longer one), weighted by 1/RTT^2. Only round trips
longer than `max_rtt_s` (seconds: a stale answer) are dropped. `error_bound_s` is half the smallest
RTT plus the largest residual of the fit (the vehicle-time error of a mapped stamp); whether that
is good enough is the user's decision (`gcs.flight.camera` compares it with the mission's limit).

`TimesyncClient` is the asyncio side: it sends requests over a `MavConnection` (every `period_s` of
wall time in real time, or from `poll()` on vehicle time in lockstep, where answers are also taken
in `poll()`, so lockstep runs stay deterministic) and feeds the answers into the estimator. Camera frames stamped with the companion's
clock are put on vehicle time with `to_vehicle_us` (`gcs.flight.frame_feed`).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gcs.link.connection import MavConnection
from mavlink_dialect.codec import MAVLinkMessage, dialect

__all__ = ["TimesyncClient", "TimesyncEstimator", "TimesyncSample", "monotonic_ns"]

log = logging.getLogger(__name__)


def monotonic_ns() -> int:
    """The companion's clock on real hardware: the host's monotonic clock [ns]."""
    return time.monotonic_ns()


@dataclass(frozen=True, slots=True)
class TimesyncSample:
    """One answered request: companion time at the round trip's midpoint, clock offset there, RTT."""

    local_s: float  # companion time, relative to the estimator's first request [s]
    offset_s: float  # vehicle - companion time at that moment [s]
    rtt_s: float


class TimesyncEstimator:
    """Offset and drift between the companion's clock (local) and vehicle time (remote).

    Args:
        window: samples the fit uses (the newest).
        max_rtt_s: round trips longer than this are dropped (a stale answer, useless even as a bound).
        min_samples: samples needed before `ready`.
        near_min_rtt: the fit keeps samples with RTT <= near_min_rtt x the window's smallest RTT
            (+ 2 ms for clock granularity): the min-RTT filter.
    """

    def __init__(self, window: int = 64, max_rtt_s: float = 2.0, min_samples: int = 4,
                 near_min_rtt: float = 1.5) -> None:
        if window < 2 or min_samples < 2 or min_samples > window:
            msg = f"timesync: need 2 <= min_samples <= window (got {min_samples}, {window})"
            raise ValueError(msg)
        if not near_min_rtt >= 1.0:
            msg = f"timesync: near_min_rtt must be >= 1 (got {near_min_rtt})"
            raise ValueError(msg)
        self.max_rtt_s = max_rtt_s
        self.near_min_rtt = near_min_rtt
        self.rtt_min_s = math.inf  # smallest round trip in the window [s]
        self.used = 0  # samples the last fit kept (the rest: RTT far above the smallest)
        self.min_samples = min_samples
        self._samples: deque[TimesyncSample] = deque(maxlen=window)
        self._local0_ns: int | None = None
        self.rejected = 0
        self.offset_s = math.nan  # vehicle - companion at the first request [s]
        self.drift = 0.0  # d(vehicle)/d(companion) - 1 [-]
        self.error_bound_s = math.inf

    # -- inputs ---------------------------------------------------------------------------------
    def on_response(self, tc1_ns: int, ts1_ns: int, recv_local_ns: int) -> bool:
        """Take one answer (`tc1` vehicle time, `ts1` our request's stamp); False when dropped."""
        rtt_ns = recv_local_ns - ts1_ns
        if rtt_ns < 0 or rtt_ns > self.max_rtt_s * 1e9 or tc1_ns <= 0:
            self.rejected += 1
            return False
        if self._local0_ns is None:
            self._local0_ns = ts1_ns
        mid_s = (ts1_ns - self._local0_ns + 0.5 * rtt_ns) * 1e-9
        offset_s = (tc1_ns - ts1_ns - 0.5 * rtt_ns) * 1e-9  # vehicle - companion at the midpoint (ints: exact)
        self._samples.append(TimesyncSample(mid_s, offset_s, rtt_ns * 1e-9))
        self._fit()
        return True

    def _fit(self) -> None:
        self.rtt_min_s = min(a.rtt_s for a in self._samples)
        cut_s = self.near_min_rtt * self.rtt_min_s + 0.002
        s = [a for a in self._samples if a.rtt_s <= cut_s]
        self.used = len(s)
        x = np.array([a.local_s for a in s])
        y = np.array([a.offset_s for a in s])
        w = 1.0 / np.maximum(np.array([a.rtt_s for a in s]), 1e-6) ** 2
        if len(s) >= 3 and float(np.ptp(x)) > 1e-3:  # drift: needs a spread of samples in time
            xm = float(np.average(x, weights=w))
            ym = float(np.average(y, weights=w))
            slope = float(np.sum(w * (x - xm) * (y - ym)) / np.sum(w * (x - xm) ** 2))
            self.drift, self.offset_s = slope, ym - slope * xm
        else:
            self.drift, self.offset_s = 0.0, float(np.average(y, weights=w))
        residual = np.abs(y - (self.offset_s + self.drift * x))
        self.error_bound_s = 0.5 * self.rtt_min_s + float(residual.max())

    # -- outputs --------------------------------------------------------------------------------
    @property
    def samples(self) -> int:
        return len(self._samples)

    @property
    def ready(self) -> bool:
        """Enough samples to map stamps."""
        return len(self._samples) >= self.min_samples

    def to_vehicle_ns(self, local_ns: int) -> int:
        """Vehicle time [ns] of a companion-clock stamp [ns].

        Raises:
            RuntimeError: no sample yet.
        """
        if self._local0_ns is None:
            msg = "timesync: no TIMESYNC answer yet"
            raise RuntimeError(msg)
        x = (local_ns - self._local0_ns) * 1e-9
        return local_ns + round((self.offset_s + self.drift * x) * 1e9)

    def to_vehicle_us(self, local_us: int) -> int:
        """Vehicle time [us] of a companion-clock stamp [us] (camera frames)."""
        return round(self.to_vehicle_ns(local_us * 1000) / 1000)

    def summary(self) -> dict[str, float | int]:
        """Figures for the flight summary."""
        return {"offset_s": self.offset_s, "drift_ppm": self.drift * 1e6, "error_bound_s": self.error_bound_s,
                "rtt_min_s": self.rtt_min_s, "samples": len(self._samples), "used": self.used,
                "rejected": self.rejected}


class TimesyncClient:
    """TIMESYNC requests over a `MavConnection`, answers into a `TimesyncEstimator`.

    Args:
        conn: the link to the autopilot.
        local_ns: the companion's clock (`monotonic_ns` on hardware; the simulated companion clock
            of an embedded simulator).
        period_s: request period (companion time).
    """

    def __init__(self, conn: MavConnection, local_ns: Callable[[], int] = monotonic_ns, period_s: float = 0.1,
                 estimator: TimesyncEstimator | None = None, *, deferred: bool = False) -> None:
        self.conn = conn
        # lockstep: answers wait for the next poll(), when the simulator is paused at a granted time,
        # so their receive stamps do not depend on how the reader task was scheduled (determinism)
        self.deferred = deferred
        self._pending: list[tuple[int, int]] = []
        self.local_ns = local_ns
        self.period_s = period_s
        self.estimator = estimator or TimesyncEstimator()
        self.sent = 0
        self._last_sent_ns: int | None = None
        self._remove = conn.add_listener(self._on_message, ("TIMESYNC",))

    def _on_message(self, msg: MAVLinkMessage) -> None:
        if not isinstance(msg, dialect.MAVLink_timesync_message) or int(msg.tc1) == 0:
            return  # the autopilot's own request: we do not serve time
        if self.deferred:
            self._pending.append((int(msg.tc1), int(msg.ts1)))
        else:
            self.estimator.on_response(int(msg.tc1), int(msg.ts1), self.local_ns())

    def send_request(self) -> None:
        """Send one TIMESYNC request stamped with the companion's clock now."""
        now = self.local_ns()
        self._last_sent_ns = now
        self.conn.send(self.conn.mav.timesync_encode(0, now))
        self.sent += 1

    def poll(self) -> None:
        """Lockstep: take the answers that arrived, then send a request if `period_s` of companion time
        has passed since the last one."""
        pending, self._pending = self._pending, []
        now = self.local_ns()
        for tc1, ts1 in pending:
            self.estimator.on_response(tc1, ts1, now)
        if self._last_sent_ns is None or self.local_ns() - self._last_sent_ns >= self.period_s * 1e9:
            self.send_request()

    async def run(self) -> None:
        """Real time: a request every `period_s` of wall time until cancelled."""
        while True:
            with contextlib.suppress(Exception):  # a closed link ends the flight elsewhere
                self.send_request()
            await asyncio.sleep(self.period_s)

    def close(self) -> None:
        self._remove()
