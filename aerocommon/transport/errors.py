"""Errors of the byte transports and URLs, the root of the link error tree.

A flat tree split by who is at fault: the caller (a bad URL), the wire (timeouts, a closed
transport) or the vehicle (a rejected command: ``CommandError``, which the GCS adds in
``gcs.link.errors`` since only the GCS sends commands). Each error also subclasses the matching
builtin so callers that only know the stdlib can still catch it.
"""

from __future__ import annotations

__all__ = [
    "LinkError",
    "LinkUrlError",
    "LinkClosed",
    "LinkTimeout",
    "TransportError",
    ]


class LinkError(Exception):
    """Base of every error raised by the transports, ``gcs.link`` and ``gcs.vehicle.proxy``."""


class LinkUrlError(LinkError, ValueError):
    """A connection URL is malformed; the message lists the accepted forms (the parser passes them)."""

    def __init__(self, url: str, reason: str, accepted_forms: str = "") -> None:
        self.url = url
        self.reason = reason
        msg = f"bad MAVLink connection URL {url!r}: {reason}"
        super().__init__(f"{msg}; accepted forms: {accepted_forms}" if accepted_forms else msg)


class TransportError(LinkError, OSError):
    """A transport could not be opened or failed (socket, serial port)."""


class LinkClosed(LinkError, ConnectionError):
    """The transport is closed (by us, or the peer ended a stream connection)."""


class LinkTimeout(LinkError, TimeoutError):
    """Nothing matching arrived within the time-out."""
