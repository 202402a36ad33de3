"""COMMAND_LONG with COMMAND_ACK, time-out, retries and IN_PROGRESS, as MAVSDK does.

Each attempt sends the COMMAND_LONG (``confirmation`` = attempt number, 0 first) and
waits ``timeout_s`` for a COMMAND_ACK for that command from the target, addressed to our system
and component (PX4 fills both with the sender's ids; an ack with 0 there is taken as ours). An
``IN_PROGRESS`` ack stops the re-sending and waits up to ``in_progress_timeout_s`` for
the final ack (each further IN_PROGRESS restarts that wait). ACCEPTED returns the ack;
any other result raises :class:`CommandRejected` with the MAV_RESULT name; no ack after
all attempts raises :class:`CommandTimeout`. Unused params should be NaN (PX4/MAVSDK).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from aerocommon.px4 import mav_cmd_name, mav_result_name
from gcs.link.errors import CommandRejected, CommandTimeout, LinkClosed
from mavlink_dialect.codec import MAVLinkMessage, dialect

if TYPE_CHECKING:
    from gcs.link.connection import MavConnection, Subscription

__all__ = ["send_command_long", "NAN"]

NAN = math.nan

CommandAck = dialect.MAVLink_command_ack_message


async def send_command_long(
    conn: MavConnection,
    target_system: int,
    target_component: int,
    command: int,
    params: Sequence[float] = (),
    *,
    timeout_s: float = 0.5,
    retries: int = 3,
    in_progress_timeout_s: float = 3.0,
    on_progress: Callable[[MAVLinkMessage], None] | None = None,
) -> CommandAck:
    """Send a command and return its ACCEPTED COMMAND_ACK.

    Args:
        params: up to 7 params; missing ones are NaN.
        timeout_s: wait per attempt [s] (MAVSDK: 0.5 s).
        retries: re-sends after the first attempt (MAVSDK: 3).
        in_progress_timeout_s: wait for the final ack after IN_PROGRESS [s].
        on_progress: called with each IN_PROGRESS ack.

    Raises:
        CommandRejected: the final ack's result is not ACCEPTED.
        CommandTimeout: no (final) ack.
    """
    if len(params) > 7:
        msg = f"COMMAND_LONG takes at most 7 params (got {len(params)})"
        raise ValueError(msg)
    p = [float(v) for v in params] + [NAN] * (7 - len(params))
    own_system, own_component = conn.codec.system_id, conn.codec.component_id

    def is_ack(m: CommandAck) -> bool:
        # Addressed to us by system *and* component: another GCS with our system id (QGroundControl
        # beside us, or a second aerograsp) gets its own acks. 0 = not filled (a MAVLink 1 ack).
        return (m.command == command and m.get_srcSystem() == target_system
                and (target_component == 0 or m.get_srcComponent() == target_component)
                and m.target_system in (0, own_system) and m.target_component in (0, own_component))

    # One queue for the whole exchange: acks that arrive back to back (IN_PROGRESS then
    # ACCEPTED in one read) are all kept, which one-shot waiters could miss.
    attempts = 0
    with conn.subscribe("COMMAND_ACK", maxsize=64) as acks:
        for attempt in range(retries + 1):
            attempts += 1
            conn.send(conn.mav.command_long_encode(target_system, target_component, command, min(attempt, 255), *p))
            ack = await _next_ack(conn, acks, is_ack, timeout_s)
            if ack is None:
                continue
            while ack.result == dialect.MAV_RESULT_IN_PROGRESS:
                if on_progress is not None:
                    on_progress(ack)
                ack = await _next_ack(conn, acks, is_ack, in_progress_timeout_s)
                if ack is None:
                    raise CommandTimeout(command, mav_cmd_name(command), attempts, in_progress_timeout_s)
            if ack.result != dialect.MAV_RESULT_ACCEPTED:
                raise CommandRejected(command, mav_cmd_name(command), ack.result, mav_result_name(ack.result))
            return ack
    raise CommandTimeout(command, mav_cmd_name(command), attempts, timeout_s)


async def _next_ack(conn: MavConnection, acks: Subscription, is_ack: Callable[[CommandAck], bool],
                    timeout_s: float) -> CommandAck | None:
    """The next matching ack within ``timeout_s`` on the connection's clock (None on time-out)."""
    try:
        async with conn.timeout(timeout_s):
            async for m in acks:
                if isinstance(m, CommandAck) and is_ack(m):
                    return m
    except TimeoutError:
        return None
    raise LinkClosed("connection closed while waiting for COMMAND_ACK")
