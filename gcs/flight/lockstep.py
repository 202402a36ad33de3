"""The flight's clock: vehicle time granted to a simulator in lockstep, or the wall clock paced.

`FlightClock` is what the flight loop and preflight wait on: `tick(t)` advances to the next control
tick (a lockstep grant, or a sleep of one period at `--speed`), `advance`/`while_advancing`/
`wait_vehicle` let preflight's requests see vehicle time pass, and `sending()` brackets one tick's
commands. It owns send batching at both ends: in lockstep `sending()` holds what the tick sends and
`LockstepClock.grant` releases it together with the next grant, in one datagram.

`LockstepClock` speaks the protocol. Protocol (DESIGN.md, `mavlink_dialect` UG_SIM_LOCKSTEP): the GCS sends a grant (time_usec > 0); the
simulator steps up to it and echoes how far it got and how many camera frames it has sent so far;
a grant of 0 hands the simulator back its own clock. A run on this clock is deterministic and
faster than real time, since nothing waits on the wall clock: the clock puts the connection's
time-outs (COMMAND_ACK, PARAM_VALUE, our HEARTBEAT schedule) on the echoed vehicle time
(`gcs.link.timebase`), so a retry happens after the same number of grants on any machine.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar

from gcs.link import LinkTimeout, MavConnection
from gcs.link.timebase import SteppedTimebase

__all__ = ["LOCKSTEP_STALL_S", "FlightClock", "FrameWaiter", "LockstepClock", "StallWatch", "settle", "wait_site"]

T = TypeVar("T")
_TARGET = (1, 1)  # the simulator's system / component
# lockstep: longest wait for the frames an echo announced; they were sent before the echo, on a local
# socket, so they arrive within milliseconds: missing after this long, they never come (issue 27)
_FRAME_WAIT_S = 5.0
_REQUEST_STEP_S = 0.02  # lockstep: vehicle time granted per step while a request awaits its answer
_SETTLE_YIELDS = 6  # lockstep: loop turns after an echo, so tasks it woke (a retry, a HEARTBEAT) send first
_SENT_YIELDS = 3  # loop turns after a tick's commands, so spawned command tasks send before the next grant
# Lockstep: wall time without a grant sent after which the run is stalled (issue 27). A flight grants
# 100 times a vehicle second and re-sends an unanswered grant every second (`echo_timeout_s`), so no
# healthy wait goes a wall second without one; 30 s also covers a machine busy with other work.
LOCKSTEP_STALL_S = 30.0
_STALL_POLL_S = 2.0  # how often the stall watch looks (wall clock)


async def settle(turns: int) -> None:
    """Give the loop up to `turns` turns, so that what the last message woke runs before we go on.

    Stops early once nothing else is ready to run: those turns would only poll the sockets, and in
    lockstep nothing the run depends on arrives unannounced (the simulator sends a tick's telemetry
    and its echo in one write, and frames are awaited by count). The same callbacks run as with
    `turns` plain `sleep(0)`s, in the same order; the loop turns saved were 9 of 15 a tick (issue 16).
    """
    ready = getattr(asyncio.get_running_loop(), "_ready", None)  # CPython's base loop: callbacks due now
    for _ in range(turns):
        if ready is not None and not ready:
            return
        await asyncio.sleep(0)


class LockstepClock:
    """Grants vehicle time over a MAVLink connection and tracks the simulator's echo.

    Args:
        conn: the connection to the simulator (a listener for UG_SIM_LOCKSTEP is added to it).
        echo_timeout_s: how long to wait for an echo before re-sending the grant (UDP may lose it).
        retries: grants sent before the link counts as lost (20: a simulator silent for 20 s is gone).
    """

    def __init__(self, conn: MavConnection, *, echo_timeout_s: float = 1.0, retries: int = 20) -> None:
        self._conn = conn
        self._echo_timeout_s = echo_timeout_s
        self._retries = retries
        self.echo_t_us = 0  # vehicle time the simulator has reached [us]
        self.echo_frames = 0  # camera frames it has sent by then
        self.last_grant_wall_s: float | None = None  # loop time of the last grant sent (the stall watch's clock)
        self._echo = asyncio.Event()
        # One wall-clock watchdog instead of an asyncio.timeout per grant (a timer scheduled and
        # cancelled 100 times a vehicle second, issue 16): it fires at the outstanding grant's
        # deadline, or re-arms itself there when the grant it was set for has been answered.
        self._deadline = 0.0  # wall time [loop s] by which the outstanding grant's echo is due
        self._expired = False
        self._watchdog: asyncio.TimerHandle | None = None
        self.timebase = SteppedTimebase()
        conn.use_timebase(self.timebase)
        conn.add_listener(self._on_echo, "UG_SIM_LOCKSTEP")

    @property
    def t_s(self) -> float:
        """Vehicle time the simulator has reached [s]."""
        return self.echo_t_us * 1e-6

    def _on_echo(self, msg: Any) -> None:  # UG_SIM_LOCKSTEP (generated message class: dynamic fields)
        self.echo_t_us = max(self.echo_t_us, int(msg.time_usec))
        self.echo_frames = max(self.echo_frames, int(msg.camera_frames))
        self._echo.set()
        self.timebase.advance(self.t_s)  # vehicle-time time-outs due by now fire (after what preceded the echo)

    def _send(self, t_us: int) -> None:
        if t_us:
            self.last_grant_wall_s = asyncio.get_running_loop().time()
        self._conn.send(self._conn.mav.ug_sim_lockstep_encode(*_TARGET, t_us, 0))
        self._conn.release_sends()  # the grant goes last, with what the tick sent before it

    async def grant(self, t_s: float) -> bool:
        """Let the simulator run to `t_s` and wait until it echoes; False when it never does (link lost)."""
        t_us = int(round(t_s * 1e6))
        loop = asyncio.get_running_loop()
        try:
            for _ in range(self._retries):  # re-send the grant if its echo got lost (UDP)
                self._echo.clear()
                self._send(t_us)
                self._arm(loop, loop.time() + self._echo_timeout_s)
                while self.echo_t_us < t_us and not self._expired:
                    self._echo.clear()
                    await self._echo.wait()
                if self.echo_t_us >= t_us:
                    return True
            return False
        finally:
            self._deadline = 0.0  # nothing outstanding: the watchdog lapses when it fires

    def _arm(self, loop: asyncio.AbstractEventLoop, deadline: float) -> None:
        self._deadline, self._expired = deadline, False
        if self._watchdog is None:
            self._watchdog = loop.call_at(deadline, self._on_watchdog, loop)

    def _on_watchdog(self, loop: asyncio.AbstractEventLoop) -> None:
        self._watchdog = None
        if not self._deadline:
            return  # no grant outstanding
        if loop.time() >= self._deadline:
            self._expired = True  # the waiter re-sends its grant
            self._echo.set()
        else:  # set for an earlier grant: wait for this one's deadline
            self._watchdog = loop.call_at(self._deadline, self._on_watchdog, loop)

    def release(self) -> None:
        """Hand the simulator back its own clock (grant 0), e.g. before disconnecting."""
        if self._watchdog is not None:
            self._watchdog.cancel()
            self._watchdog = None
        self._send(0)


def wait_site(task: asyncio.Task[Any]) -> str:
    """Where `task` is suspended: its await chain (`file:line function`), the innermost four links.

    `Task.get_stack` gives only the outermost frame of a suspended coroutine; the chain is followed
    through `cr_await` (and into a task it awaits) instead.
    """
    sites: list[str] = []
    aw: Any = task.get_coro()
    for _ in range(64):  # a chain deeper than this is not ours to print
        if isinstance(aw, asyncio.Task):
            aw = aw.get_coro()
        frame = getattr(aw, "cr_frame", None) or getattr(aw, "gi_frame", None) or getattr(aw, "ag_frame", None)
        if frame is None:
            if aw is not None:
                sites.append(type(aw).__name__)  # a bare Future or Event waiter
            break
        sites.append(f"{Path(frame.f_code.co_filename).name}:{frame.f_lineno} {frame.f_code.co_name}")
        aw = getattr(aw, "cr_await", None) or getattr(aw, "gi_yieldfrom", None) or getattr(aw, "ag_await", None)
    return " > ".join(sites[-4:]) if sites else "nowhere (the task is not suspended)"


class GrantClock(Protocol):
    """What the stall watch reads of a `LockstepClock`."""

    @property
    def last_grant_wall_s(self) -> float | None: ...

    @property
    def t_s(self) -> float: ...


class StallWatch:
    """Lockstep's last guard (issue 27, DESIGN.md: "lockstep never waits unbounded"): every wait that
    grants time is bounded by its own retries; a wait that grants none (an await on something only
    vehicle time would end) would stop the run for ever. When no grant has been sent for `limit_s` of
    wall time, the watch names the wait (`wait_site` of the flight's task) and cancels that task;
    `reason` then says why, so the flight can end as `lockstep_stalled` instead of a Ctrl-C.
    """

    def __init__(self, clock: GrantClock, task: asyncio.Task[Any], limit_s: float = LOCKSTEP_STALL_S) -> None:
        self._clock = clock
        self._task = task
        self._limit_s = limit_s
        self.reason: str | None = None
        loop = asyncio.get_running_loop()
        self._since = loop.time()  # before the first grant: from the watch's start
        self._timer: asyncio.TimerHandle | None = loop.call_later(min(_STALL_POLL_S, limit_s), self._check)

    def _check(self) -> None:
        loop = asyncio.get_running_loop()
        last = self._clock.last_grant_wall_s
        quiet = loop.time() - max(last if last is not None else self._since, self._since)
        if quiet < self._limit_s:
            self._timer = loop.call_later(min(_STALL_POLL_S, self._limit_s), self._check)
            return
        self._timer = None
        self.reason = (f"no vehicle time granted for {quiet:.0f} s of wall time at vehicle time "
                       f"{self._clock.t_s:.2f} s, waiting in {wait_site(self._task)}")
        self._task.cancel(self.reason)

    def stop(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None


class FrameWaiter(Protocol):
    """The camera side the clock drives in lockstep (`gcs.flight.camera.FlightCamera` is one)."""

    def poll(self) -> None:
        """A TIMESYNC request when one is due (on vehicle time in lockstep: deterministic)."""
        ...

    async def wait_frames(self, count: int, timeout_s: float) -> bool:
        """Until the camera has read `count` frames (at most `timeout_s`); False: they did not come."""
        ...

    @property
    def frames_read(self) -> int:
        """Frames read so far."""
        ...


class FlightClock:
    """Vehicle time for one flight (see the module doc).

    Args:
        conn: the flight's connection (in lockstep a `LockstepClock` is put on it).
        camera: polled and waited for on every lockstep grant.
        vehicle_t_s: the vehicle's time now (its newest telemetry) [s].
        lockstep: grant vehicle time to the simulator; else pace on the wall clock.
        speed: wall-clock pacing: vehicle seconds per wall second.
    """

    def __init__(self, conn: MavConnection, camera: FrameWaiter, vehicle_t_s: Callable[[], float], *,
                 lockstep: bool, speed: float = 1.0) -> None:
        self._conn = conn
        self._camera = camera
        self._vehicle_t_s = vehicle_t_s
        self._speed = speed
        self.lockstep = LockstepClock(conn) if lockstep else None
        self.link_lost = False  # lockstep: a grant was never echoed
        self.stall: str | None = None  # lockstep: a bounded wait ran out (the flight ends `lockstep_stalled`)

    def link_time(self) -> float:
        """The link watchdog's clock [s]: echoed vehicle time in lockstep, the loop's wall clock otherwise."""
        return self.lockstep.t_s if self.lockstep is not None else asyncio.get_running_loop().time()

    async def tick(self, t_s: float, period_s: float) -> None:
        """The next control tick: lockstep grants up to `t_s`; otherwise one period passes at the speed."""
        if self.lockstep is not None:
            await self.advance(t_s)
        else:
            await asyncio.sleep(period_s / self._speed)

    async def advance(self, t_s: float) -> None:
        """Lockstep: grant vehicle time up to t_s and wait for the echo and its camera frames."""
        if self.lockstep is None:
            msg = "advance() needs the lockstep clock"
            raise RuntimeError(msg)
        self._camera.poll()  # TIMESYNC on vehicle time in lockstep (deterministic)
        if not await self.lockstep.grant(t_s):
            self.link_lost = True
            return
        if self.stall is None and not await self._camera.wait_frames(self.lockstep.echo_frames, _FRAME_WAIT_S):
            # later grants no longer wait for frames: the run ends, at full speed, as lockstep_stalled
            self.stall = (f"the camera frames the simulator's echo announced at vehicle time {self.lockstep.t_s:.2f} s "
                          f"did not arrive within {_FRAME_WAIT_S:g} s (read {self._camera.frames_read}, announced "
                          f"{self.lockstep.echo_frames})")
        # Telemetry queued with the echo is dispatched; what it woke (an answer's waiter, a vehicle-time
        # time-out and its retry, our HEARTBEAT) runs now, a fixed number of turns, never by wall time.
        await settle(_SETTLE_YIELDS)

    async def while_advancing(self, request: Awaitable[T]) -> T:
        """Await a request; in lockstep grant time in fixed steps meanwhile (its time-outs and retries
        count vehicle time; a simulator with link faults handles uplink messages only as time passes).

        The answer is taken only after a grant's echo, never as soon as it happens to arrive: the
        number of grants before it is used is then the same on any machine (determinism).
        """
        if self.lockstep is None:
            return await request
        task = asyncio.ensure_future(request)
        await settle(_SETTLE_YIELDS)  # let it send
        t = self.lockstep.t_s
        while True:
            t += _REQUEST_STEP_S
            await self.advance(t)
            if task.done():
                return task.result()
            if self.link_lost:
                task.cancel()
                with contextlib.suppress(BaseException):
                    await task
                msg = "link lost (no lockstep echo) while waiting for an answer"
                raise LinkTimeout(msg)

    async def wait_vehicle(self, ready: Callable[[], bool], timeout_s: float) -> None:
        """Let telemetry arrive (vehicle time in lockstep, wall time otherwise) until `ready()`."""
        t0 = self._vehicle_t_s()
        for k in range(int(timeout_s / 0.05)):
            if ready() or self.link_lost:  # no echo: no vehicle time will pass
                return
            if self.lockstep is not None:
                await self.advance(t0 + 0.05 * (k + 1))
            else:
                await asyncio.sleep(0.05)

    @contextlib.asynccontextmanager
    async def sending(self) -> AsyncIterator[None]:
        """One tick's commands: in lockstep held until the next grant (one datagram with it); afterwards
        the loop turns that let the command tasks they spawned send before that grant (determinism)."""
        if self.lockstep is not None:
            self._conn.hold_sends()
        yield
        await settle(_SENT_YIELDS)

    def release(self) -> None:
        """Lockstep: hand the simulator back its own clock (before disconnecting)."""
        if self.lockstep is not None:
            self.lockstep.release()
