"""Parse MAVLink connection URLs (mavutil/MAVProxy and MAVSDK forms).

Accepted::

    udpin:HOST:PORT     udpin://HOST:PORT   listen on HOST:PORT, reply to whoever sends
    udpout:HOST:PORT    udpout://HOST:PORT  send to HOST:PORT from an ephemeral port
    tcp:HOST:PORT       tcp://HOST:PORT     TCP client (also tcpout:, tcpout://)
    tcpin:HOST:PORT     tcpin://HOST:PORT   TCP server
    DEVICE:BAUD         serial://DEVICE:BAUD   serial port, e.g. /dev/ttyACM0:921600,
                                               serial:///dev/ttyACM0:921600, COM3:57600

An empty HOST means all interfaces for the listening forms (``udpin://:14540``) and
127.0.0.1 for the sending forms. IPv6 hosts go in brackets (``udpin:[::]:14540``).
Port 0 is allowed only for the listening forms (the OS picks one; tests use it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from aerocommon.transport.errors import LinkUrlError

__all__ = ["ACCEPTED_FORMS", "LinkUrl", "parse_link_url"]

ACCEPTED_FORMS = ("udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, DEVICE:BAUD "
                  "(e.g. /dev/ttyACM0:921600), or the MAVSDK forms udpin://HOST:PORT, udpout://HOST:PORT, "
                  "tcp://HOST:PORT, tcpin://HOST:PORT, serial:///dev/ttyACM0:921600")

Kind = Literal["udpin", "udpout", "tcp", "tcpin", "serial"]
_SCHEMES: dict[str, Kind] = {
    "udpin": "udpin", "udp": "udpin", "udpout": "udpout",
    "tcp": "tcp", "tcpout": "tcp", "tcpin": "tcpin", "serial": "serial",
}
_LISTENING = ("udpin", "tcpin")
_HOSTPORT = re.compile(r"^(?:\[(?P<v6>[0-9A-Fa-f:.]+)\]|(?P<host>[^:\[\]/\s]*)):(?P<port>\d+)$")
_BAUDS_MAX = 20_000_000


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed connection URL.

    ``host``/``port`` are set for the network kinds, ``device``/``baud`` for serial.
    """

    kind: Kind
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def listens(self) -> bool:
        """True for udpin/tcpin: we bind and wait for the peer."""
        return self.kind in _LISTENING

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial://{self.device}:{self.baud}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.kind}://{host}:{self.port}"


def parse_link_url(url: str) -> LinkUrl:
    """Parse ``url`` into a :class:`LinkUrl`.

    Raises:
        LinkUrlError: the URL matches none of the accepted forms (the message lists them).
    """
    if not isinstance(url, str) or not url.strip():
        raise LinkUrlError(str(url), "empty URL", ACCEPTED_FORMS)
    text = url.strip()
    scheme, sep, rest = text.partition(":")
    key = scheme.lower()
    if sep and key in _SCHEMES:
        kind = _SCHEMES[key]
        if rest.startswith("//"):
            rest = rest[2:]
        if kind == "serial":
            return _parse_serial(url, rest)
        return _parse_network(url, kind, rest)
    if text.startswith("/") or re.match(r"^COM\d+:", text, re.IGNORECASE):
        return _parse_serial(url, text)
    if "://" in text:
        raise LinkUrlError(url, f"unknown scheme {scheme!r}", ACCEPTED_FORMS)
    raise LinkUrlError(url, "no known scheme and not a serial DEVICE:BAUD", ACCEPTED_FORMS)


def _parse_network(url: str, kind: Kind, rest: str) -> LinkUrl:
    m = _HOSTPORT.match(rest)
    if m is None:
        raise LinkUrlError(url, f"{kind} needs HOST:PORT (got {rest!r})", ACCEPTED_FORMS)
    host = m.group("v6") or m.group("host") or ""
    port = int(m.group("port"))
    if port > 65535:
        raise LinkUrlError(url, f"port must be 0..65535 (got {port})", ACCEPTED_FORMS)
    listens = kind in _LISTENING
    if port == 0 and not listens:
        raise LinkUrlError(url, f"{kind} needs a port 1..65535 to send to (got 0)", ACCEPTED_FORMS)
    if not host:
        host = "0.0.0.0" if listens else "127.0.0.1"
    return LinkUrl(kind=kind, host=host, port=port)


def _parse_serial(url: str, rest: str) -> LinkUrl:
    device, sep, baud_text = rest.rpartition(":")
    if not sep or not device:
        raise LinkUrlError(url, f"serial needs DEVICE:BAUD (got {rest!r})", ACCEPTED_FORMS)
    if not baud_text.isdigit():
        raise LinkUrlError(url, f"serial baud rate must be a positive integer (got {baud_text!r})", ACCEPTED_FORMS)
    baud = int(baud_text)
    if not 0 < baud <= _BAUDS_MAX:
        raise LinkUrlError(url, f"serial baud rate must be 1..{_BAUDS_MAX} (got {baud})", ACCEPTED_FORMS)
    return LinkUrl(kind="serial", device=device, baud=baud)
