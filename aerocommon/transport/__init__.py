"""Byte transports both ends use: UDP, TCP (client and server), serial ports and ptys, and URL parsing.

Interface: ``send(bytes)`` (never blocks; drops and counts when it cannot), ``await recv() -> bytes``
(raises LinkClosed when closed), ``await aclose()``. ``open_transport(url)`` opens what a URL names
(``udpin:``/``udpout:``/``tcp:``/``tcpin:``/``DEVICE:BAUD`` and the MAVSDK ``scheme://`` forms).
"""

from aerocommon.transport.errors import LinkClosed, LinkError, LinkTimeout, LinkUrlError, TransportError
from aerocommon.transport.transports import (
    FdTransport,
    PtyTransport,
    SerialTransport,
    TcpServerTransport,
    TcpTransport,
    Transport,
    TransportStats,
    UdpTransport,
    open_transport,
)
from aerocommon.transport.url import LinkUrl, parse_link_url

__all__ = [
    "FdTransport", "LinkClosed", "LinkError", "LinkTimeout", "LinkUrl", "LinkUrlError", "PtyTransport",
    "SerialTransport", "TcpServerTransport", "TcpTransport", "Transport", "TransportError", "TransportStats",
    "UdpTransport", "open_transport", "parse_link_url",
]
