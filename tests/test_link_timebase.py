"""Time-outs on a stepped (lockstep vehicle) clock: retries count granted time, not the wall clock."""

from __future__ import annotations

import asyncio

import pytest
from test_vehicle_commands import vehicle_and_autopilot

from gcs.link import CommandTimeout
from gcs.link.timebase import SteppedTimebase
from mavlink_dialect.codec import dialect


class TestSteppedTimebase:
    async def test_that_a_timeout_fires_only_when_the_clock_passes_its_deadline(self) -> None:
        tb = SteppedTimebase(10.0)
        fired: list[str] = []

        async def wait() -> None:
            try:
                async with tb.timeout(0.5):
                    await asyncio.Event().wait()
            except TimeoutError:
                fired.append("timeout")

        task = asyncio.create_task(wait())
        await asyncio.sleep(0.05)  # wall time passes: nothing
        tb.advance(10.4)
        for _ in range(3):
            await asyncio.sleep(0)
        assert fired == []
        tb.advance(10.5)
        await asyncio.wait_for(task, 1.0)
        assert fired == ["timeout"]

    async def test_that_timers_fire_in_deadline_order_and_a_cancelled_one_never(self) -> None:
        tb = SteppedTimebase()
        order: list[int] = []
        tb.call_at(2.0, lambda: order.append(2))
        tb.call_at(1.0, lambda: order.append(1))
        cancel = tb.call_at(1.5, lambda: order.append(15))
        tb.call_at(1.0, lambda: order.append(11))  # a tie fires in the order set
        cancel()
        tb.advance(3.0)
        assert order == [1, 11, 2]


class TestConnectionOnAStepClock:
    async def test_that_a_lost_ack_is_retried_after_granted_time_whatever_the_wall_clock(self) -> None:
        async with vehicle_and_autopilot(command_timeout_s=0.5, command_retries=2) as (vehicle, ap):
            tb = SteppedTimebase()
            vehicle.conn.use_timebase(tb)
            ap.script[dialect.MAV_CMD_NAV_LAND] = ["drop", dialect.MAV_RESULT_ACCEPTED]
            task = asyncio.create_task(vehicle.land())
            await asyncio.sleep(0.8)  # longer than the 0.5 s time-out on the wall clock: no retry yet
            assert len(ap.commands) == 1 and not task.done()
            tb.advance(0.5)  # vehicle time passes the time-out: the retry goes out and is acked
            await asyncio.wait_for(task, 2.0)
            assert [c.confirmation for c in ap.commands] == [0, 1]

    async def test_that_without_granted_time_the_command_times_out_only_when_time_is_granted(self) -> None:
        async with vehicle_and_autopilot(command_timeout_s=0.2, command_retries=1) as (vehicle, ap):
            tb = SteppedTimebase()
            vehicle.conn.use_timebase(tb)
            ap.script[dialect.MAV_CMD_NAV_TAKEOFF] = ["drop"] * 4
            task = asyncio.create_task(vehicle.takeoff())
            for k in range(1, 5):
                await asyncio.sleep(0.05)
                tb.advance(0.1 * k)
            with pytest.raises(CommandTimeout):
                await asyncio.wait_for(task, 2.0)
            assert len(ap.commands) == 2



