"""The lockstep clock: vehicle time granted to a simulator that advances only as far as allowed.

Protocol (DESIGN.md, `mavlink_dialect` UG_SIM_LOCKSTEP): the GCS sends a grant (time_usec > 0); the
simulator steps up to it and echoes how far it got and how many camera frames it has sent so far;
a grant of 0 hands the simulator back its own clock. A run on this clock is deterministic and
faster than real time, since nothing waits on the wall clock: the clock puts the connection's
time-outs (COMMAND_ACK, PARAM_VALUE, our HEARTBEAT schedule) on the echoed vehicle time
(`gcs.link.timebase`), so a retry happens after the same number of grants on any machine.
"""

from __future__ import annotations

import asyncio
from typing import Any

from gcs.link import MavConnection
from gcs.link.timebase import SteppedTimebase

__all__ = ["LockstepClock", "settle"]

_TARGET = (1, 1)  # the simulator's system / component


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
        retries: grants sent before the link counts as lost.
    """

    def __init__(self, conn: MavConnection, *, echo_timeout_s: float = 1.0, retries: int = 50) -> None:
        self._conn = conn
        self._echo_timeout_s = echo_timeout_s
        self._retries = retries
        self.echo_t_us = 0  # vehicle time the simulator has reached [us]
        self.echo_frames = 0  # camera frames it has sent by then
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
