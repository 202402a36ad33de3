"""One clock (issue 14): the TIMESYNC estimator, PX4's answer in the simulator, the companion clock, and
the client against the real simulator over UDP on 127.0.0.1."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from gcs.link import MavConnection
from gcs.link.timesync import TimesyncClient, TimesyncEstimator
from hil_sim.config.sim import SimConfig
from hil_sim.px4.timesync import CompanionClock, CompanionClockConfig, timesync_answer
from hil_sim.server.server import SimServer
from mavlink_dialect import jamming_gripper as mav

OFFSET_S, DRIFT_PPM = 4321.25, 350.0


def _exchange(est: TimesyncEstimator, clock: CompanionClock, t_vehicle_s: float, up_s: float, down_s: float) -> None:
    """One request/answer: sent at vehicle time t - up, read by the vehicle at t, back after down."""
    ts1 = clock.ns(t_vehicle_s - up_s)
    est.on_response(round(t_vehicle_s * 1e9), ts1, clock.ns(t_vehicle_s + down_s))


class TestEstimator:
    def test_that_offset_and_drift_are_found_within_the_stated_bound(self) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=OFFSET_S, drift_ppm=DRIFT_PPM))
        est = TimesyncEstimator()
        rng = np.random.default_rng(1)
        for k in range(200):  # 20 s of requests at 10 Hz, asymmetric random link delays up to 8 ms
            _exchange(est, clock, 1.0 + 0.1 * k, float(rng.uniform(0, 0.008)), float(rng.uniform(0, 0.008)))
        assert est.ready and est.rejected == 0
        assert est.drift * 1e6 == pytest.approx(-DRIFT_PPM, abs=150.0)  # over a 6.4 s window of +-4 ms noise
        assert est.error_bound_s < 0.01
        for t in (15.0, 21.0, 25.0):  # inside and a little past the window
            err_s = abs(est.to_vehicle_us(clock.us(t)) * 1e-6 - t)
            assert err_s <= est.error_bound_s + 5e-4

    def test_that_round_trips_longer_than_the_limit_are_dropped(self) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=10.0))
        est = TimesyncEstimator(max_rtt_s=0.05, min_samples=3)
        _exchange(est, clock, 1.0, 0.2, 0.2)  # a queued request: RTT 0.4 s
        est.on_response(2_000_000_000, clock.ns(2.0), clock.ns(1.9))  # answer before the request: impossible
        assert est.rejected == 2 and not est.ready and est.samples == 0
        with pytest.raises(RuntimeError, match="no TIMESYNC answer"):
            est.to_vehicle_ns(0)
        for k in range(3):
            _exchange(est, clock, 2.0 + k, 0.001, 0.001)
        assert est.ready and abs(est.to_vehicle_us(clock.us(4.0)) - 4_000_000) <= 2

    def test_that_bad_window_settings_are_refused(self) -> None:
        with pytest.raises(ValueError, match="min_samples"):
            TimesyncEstimator(window=4, min_samples=8)


class TestSimulatorSide:
    def test_that_the_simulator_answers_a_request_as_px4_does(self) -> None:
        m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        answer = timesync_answer(m, 12.5, m.timesync_encode(0, 777_000_111))
        assert answer is not None and answer.get_type() == "TIMESYNC"
        assert (answer.tc1, answer.ts1) == (12_500_000_000, 777_000_111)
        assert timesync_answer(m, 12.5, m.timesync_encode(5, 777)) is None  # an answer is not answered

    def test_that_the_companion_clock_has_the_configured_offset_and_drift(self) -> None:
        clock = CompanionClock(CompanionClockConfig(offset_s=2.0, drift_ppm=1000.0))
        assert clock.us(0.0) == 2_000_000 and clock.ns(100.0) == 102_100_000_000
        assert CompanionClock().us(3.25) == 3_250_000  # default: vehicle time
        with pytest.raises(ValueError):
            CompanionClockConfig(drift_ppm=1e5)


async def test_that_the_client_syncs_to_the_simulator_over_udp() -> None:
    """Real time, real UDP: the simulator's vehicle clock against its companion clock with offset and drift."""
    conn = await MavConnection.open("udpin:127.0.0.1:0")
    port = conn.transport.local_address[1]  # type: ignore[attr-defined]
    cfg = SimConfig.model_validate({"companion_clock": {"offset_s": OFFSET_S, "drift_ppm": DRIFT_PPM}})
    async with SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], camera_port=None, speed=1.0) as srv:
        conn.start()
        await conn.wait_heartbeat(timeout_s=10.0)
        client = TimesyncClient(conn, local_ns=lambda: srv.companion.ns(srv.vehicle_time_s), period_s=0.05)
        task = asyncio.create_task(client.run())
        try:
            async with asyncio.timeout(10.0):
                while client.estimator.samples < 12:
                    await asyncio.sleep(0.05)
        finally:
            task.cancel()
            client.close()
        est = client.estimator
        t = srv.vehicle_time_s
        err_s = abs(est.to_vehicle_us(srv.companion.us(t)) * 1e-6 - t)
        assert est.offset_s == pytest.approx(-OFFSET_S, abs=0.05)
        assert est.error_bound_s < 0.05 and err_s <= est.error_bound_s + 2e-3
    await conn.aclose()
