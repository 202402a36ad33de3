"""Errors of the MAVLink link and the vehicle proxy.

The transport errors (bad URL, closed or failed transport, time-out) live in the neutral layer,
``aerocommon.transport.errors``, and are re-exported here; the command errors are the GCS's own.
"""

from __future__ import annotations

from aerocommon.transport.errors import LinkClosed, LinkError, LinkTimeout, LinkUrlError, TransportError

__all__ = [
    "LinkError",
    "LinkUrlError",
    "LinkClosed",
    "LinkTimeout",
    "TransportError",
    "CommandError",
    "CommandRejected",
    "CommandTimeout",
    "ParamError",
]


class CommandError(LinkError):
    """A COMMAND_LONG did not succeed."""


class CommandRejected(CommandError, RuntimeError):
    """The vehicle answered a command with a COMMAND_ACK result other than ACCEPTED.

    Attributes:
        command: MAV_CMD id; command_name: its enum name.
        result: MAV_RESULT value; result_name: its enum name (e.g. ``MAV_RESULT_DENIED``).
    """

    def __init__(self, command: int, command_name: str, result: int, result_name: str) -> None:
        self.command = command
        self.command_name = command_name
        self.result = result
        self.result_name = result_name
        msg = f"command {command_name} ({command}) rejected by the vehicle: {result_name} ({result})"
        super().__init__(msg)


class CommandTimeout(CommandError, TimeoutError):
    """No final COMMAND_ACK for a command after all retries."""

    def __init__(self, command: int, command_name: str, attempts: int, timeout_s: float) -> None:
        self.command = command
        self.command_name = command_name
        self.attempts = attempts
        self.timeout_s = timeout_s
        msg = (f"command {command_name} ({command}): no COMMAND_ACK after {attempts} attempt(s) "
               f"of {timeout_s:g} s each")
        super().__init__(msg)


class ParamError(CommandError, ValueError):
    """A PARAM_SET was answered with a different value (unknown or read-only parameter)."""

    def __init__(self, name: str, requested: float, got: float | None) -> None:
        self.name = name
        self.requested = requested
        self.got = got
        msg = f"parameter {name!r}: set to {requested!r} but the vehicle reports {got!r}"
        super().__init__(msg)
