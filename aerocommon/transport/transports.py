"""Open a transport from a connection URL (see :mod:`aerocommon.transport.url` for the forms)."""

from __future__ import annotations

from aerocommon.transport.serial_port import FdTransport, PtyTransport, SerialTransport
from aerocommon.transport.tcp import TcpServerTransport, TcpTransport
from aerocommon.transport.transport import Transport, TransportStats
from aerocommon.transport.udp import UdpTransport
from aerocommon.transport.url import LinkUrl, parse_link_url

__all__ = [
    "Transport", "TransportStats", "UdpTransport", "TcpTransport", "TcpServerTransport",
    "FdTransport", "SerialTransport", "PtyTransport", "open_transport",
]


async def open_transport(url: str | LinkUrl, *, connect_timeout_s: float = 5.0) -> Transport:
    """Open the transport a URL names.

    ``udpin``/``tcpin`` listen, ``udpout`` sends to a fixed peer, ``tcp`` connects (waiting
    at most ``connect_timeout_s``), ``DEVICE:BAUD`` opens a serial port.

    Raises:
        LinkUrlError: malformed URL.
        TransportError: the socket or port cannot be opened.
    """
    u = parse_link_url(url) if isinstance(url, str) else url
    if u.kind == "udpin":
        return await UdpTransport.open(local=(u.host, u.port))
    if u.kind == "udpout":
        return await UdpTransport.open(remote=(u.host, u.port), follow_sender=False)
    if u.kind == "tcp":
        return await TcpTransport.connect(u.host, u.port, timeout_s=connect_timeout_s)
    if u.kind == "tcpin":
        return await TcpServerTransport.listen(u.host, u.port)
    return await SerialTransport.open(u.device, u.baud)
