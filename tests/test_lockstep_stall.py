"""Lockstep never waits unbounded (issue 27 item 1): the stall watch names the wait and ends it."""

from __future__ import annotations

import asyncio

import pytest

from gcs.flight.lockstep import StallWatch, wait_site


class _Clock:
    def __init__(self) -> None:
        self.last_grant_wall_s: float | None = None
        self.t_s = 5.5


async def _answer_that_never_comes(never: asyncio.Event) -> None:
    await never.wait()


async def _preflight_step(never: asyncio.Event) -> None:
    await _answer_that_never_comes(never)


class TestStallWatch:
    def test_that_a_wait_granting_no_time_is_cancelled_with_its_place_named(self) -> None:
        async def main() -> str | None:
            never = asyncio.Event()
            task = asyncio.ensure_future(_preflight_step(never))
            await asyncio.sleep(0)
            watch = StallWatch(_Clock(), task, limit_s=0.3)
            with pytest.raises(asyncio.CancelledError):
                await task
            return watch.reason

        reason = asyncio.run(main())
        assert reason is not None
        assert "vehicle time 5.50 s" in reason
        assert "_preflight_step" in reason and "_answer_that_never_comes" in reason  # the await chain

    def test_that_grants_keep_it_quiet(self) -> None:
        async def main() -> str | None:
            clock = _Clock()
            never = asyncio.Event()
            task = asyncio.ensure_future(_preflight_step(never))
            watch = StallWatch(clock, task, limit_s=0.3)
            loop = asyncio.get_running_loop()
            for _ in range(10):  # 1 s of a flight granting every 0.1 s
                clock.last_grant_wall_s = loop.time()
                await asyncio.sleep(0.1)
            watch.stop()
            assert not task.done()
            task.cancel()
            return watch.reason

        assert asyncio.run(main()) is None

    def test_that_the_site_of_a_task_is_its_innermost_awaits(self) -> None:
        async def main() -> str:
            never = asyncio.Event()
            task = asyncio.ensure_future(_preflight_step(never))
            await asyncio.sleep(0)
            site = wait_site(task)
            task.cancel()
            return site

        site = asyncio.run(main())
        assert site.index("_preflight_step") < site.index("_answer_that_never_comes")  # outermost first
        assert "test_lockstep_stall.py" in site
