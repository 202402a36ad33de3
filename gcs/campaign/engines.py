"""Where the flights of a campaign run: `local` (warm workers or a process per flight) or `ray` (a cluster).

Both engines call the same `fly_one(task)` and hand every result to ``on_result`` in the driver's
thread as soon as it finishes, so the store writes one row per finished run in completion order.

`local`: each of K threads hands one flight at a time to a process and waits for it (the flight is the
work, the thread only waits, so threads are enough and nothing has to be pickled): by default a warm
worker of a `pool.WorkerPool` (K of them, each flying run after run in one interpreter), with
``fresh_process`` a new ``python -m gcs run`` per flight. `ray`: `fly_one` as a Ray remote function
with ``num_cpus=1``, a new ``python -m gcs run`` per flight on its node; ``ray.init(address=...)``
joins an existing cluster (``auto`` or ``ray://HOST:10001``), no address starts a local Ray with K CPUs.
Ray is the optional extra ``aerograsp[cluster]``; it is imported only here, only when asked for. On a
cluster every node needs aerograsp installed; run directories are created on the node that flies the
run, results travel back to the driver.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any

from gcs.campaign.pool import WorkerPool
from gcs.campaign.runner import RunResult, RunTask, fly_one, stop_all_flights

__all__ = ["RayUnavailable", "default_workers", "run_local", "run_ray"]

OnResult = Callable[[RunResult], None]


class RayUnavailable(RuntimeError):
    """`--engine ray` without the `cluster` extra installed."""


def default_workers() -> int:
    return os.cpu_count() or 1


def run_local(tasks: Iterable[RunTask], workers: int, on_result: OnResult, *, fresh_process: bool = False,
              campaign_dir: Path | None = None) -> None:
    """Fly every task with at most ``workers`` flights at once; stop all flights if interrupted.

    ``fresh_process``: a new interpreter per flight instead of warm workers; ``campaign_dir`` labels the
    warm workers' command lines (`ps` shows which campaign they serve).
    """
    pending: set[Future[RunResult]] = set()
    queue = iter(tasks)
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="flight")
    warm = WorkerPool(str(campaign_dir) if campaign_dir is not None else None)
    flyer = None if fresh_process else warm.fly
    try:
        for task in queue:  # keep exactly `workers` flights in progress, submit the next as one ends
            pending.add(pool.submit(fly_one, task, flyer))
            if len(pending) >= workers:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    on_result(f.result())
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                on_result(f.result())
    except BaseException:
        for f in pending:
            f.cancel()
        warm.stop()  # before the signals: a flight thread starting now must not start a worker after them
        stop_all_flights()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        warm.close()


def ray_slots() -> int:
    """CPUs of the Ray cluster this driver is connected to (for runs per core-hour)."""
    import ray

    return int(ray.cluster_resources().get("CPU", 1))


def run_ray(tasks: Iterable[RunTask], workers: int | None, address: str | None, on_result: OnResult) -> int:
    """Fly every task as a Ray task; returns the CPU count the runs were spread over.

    Raises:
        RayUnavailable: ray is not installed.
    """
    try:
        import ray
    except ModuleNotFoundError:
        raise RayUnavailable("--engine ray needs Ray: pip install 'aerograsp[cluster]'") from None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    init_kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                   "ignore_reinit_error": True}
    if address:
        ray.init(address=address, **init_kwargs)
    else:
        ray.init(num_cpus=workers or default_workers(), **init_kwargs)
    remote_fly = ray.remote(num_cpus=1, max_retries=0)(fly_one)
    slots = ray_slots()
    limit = workers if (address and workers) else slots  # never queue more than the CPUs can fly
    queue = iter(tasks)
    pending: list[Any] = []
    try:
        for task in queue:
            pending.append(remote_fly.remote(task))
            if len(pending) >= limit:
                pending = _collect(ray, pending, on_result)
        while pending:
            pending = _collect(ray, pending, on_result)
    except BaseException:
        for ref in pending:
            ray.cancel(ref)  # raises KeyboardInterrupt in the task: fly_one kills its flight
        raise
    finally:
        ray.shutdown()
    return min(limit, slots)


def _collect(ray: Any, pending: list[Any], on_result: OnResult) -> list[Any]:
    done, rest = ray.wait(pending, num_returns=1)
    for ref in done:
        on_result(ray.get(ref))
    return list(rest)
