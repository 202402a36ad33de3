"""Serial-port and pseudo-terminal transports, read with ``loop.add_reader`` on the fd.

Wire contract: a raw byte stream of MAVLink frames (8N1, no flow control, no framing).

* :class:`SerialTransport` opens a device with pyserial (non-blocking, ``timeout=0``) and
  watches its file descriptor; no read ever blocks the event loop. Writes go straight to
  the fd; what the driver does not take at once is buffered and written when the fd is
  writable again (up to 1 MiB, then dropped and counted).
* :class:`PtyTransport` creates a pseudo-terminal pair, serves the master side and
  exposes the slave's path (``device``), which a GCS opens as ``DEVICE:BAUD``. The
  simulator's ``--serial-pty`` uses it to stand in for a flight controller's USB port.
"""

from __future__ import annotations

import asyncio
import errno
import os
import tty

from aerocommon.transport.errors import TransportError
from aerocommon.transport.transport import Transport

__all__ = ["FdTransport", "SerialTransport", "PtyTransport"]

_MAX_PENDING = 1 << 20
_READ_SIZE = 65536


class FdTransport(Transport):
    """A byte stream over a non-blocking file descriptor (tty, pty master, pipe)."""

    def __init__(self, fd: int, *, close_fd: bool = True, eof_closes: bool = True) -> None:
        super().__init__()
        self._fd = fd
        self._close_fd = close_fd
        self._eof_closes = eof_closes
        self._pending = bytearray()
        self._writer_armed = False
        self._loop = asyncio.get_running_loop()
        os.set_blocking(fd, False)
        self._loop.add_reader(fd, self._on_readable)

    @property
    def fd(self) -> int:
        return self._fd

    def _on_readable(self) -> None:
        try:
            data = os.read(self._fd, _READ_SIZE)
        except BlockingIOError:
            return
        except OSError as exc:
            # EIO on a pty master whose slave is not open: nothing to read, not fatal.
            self.stats.errors += 1
            if exc.errno != errno.EIO or self._eof_closes:
                self._shutdown()
            return
        if not data:
            if self._eof_closes:
                self._shutdown()
            return
        self._deliver(data)

    def send(self, data: bytes) -> None:
        if self._closed:
            self.stats.tx_dropped += 1
            return
        if self._pending:
            if len(self._pending) + len(data) > _MAX_PENDING:
                self.stats.tx_dropped += 1
                return
            self._pending += data
            self._count_tx(data)
            return
        try:
            n = os.write(self._fd, data)
        except BlockingIOError:
            n = 0
        except OSError:
            self.stats.errors += 1
            self.stats.tx_dropped += 1
            return
        self._count_tx(data)
        if n < len(data):
            self._pending += data[n:]
            self._arm_writer()

    def _arm_writer(self) -> None:
        if not self._writer_armed:
            self._loop.add_writer(self._fd, self._on_writable)
            self._writer_armed = True

    def _on_writable(self) -> None:
        try:
            n = os.write(self._fd, self._pending)
        except BlockingIOError:
            return
        except OSError:
            self.stats.errors += 1
            self._pending.clear()
            n = 0
        del self._pending[:n]
        if not self._pending:
            self._loop.remove_writer(self._fd)
            self._writer_armed = False

    def _shutdown(self) -> None:
        if self._fd < 0:
            return
        self._loop.remove_reader(self._fd)
        if self._writer_armed:
            self._loop.remove_writer(self._fd)
            self._writer_armed = False
        if self._close_fd:
            os.close(self._fd)
        self._fd = -1
        self._mark_closed()

    async def aclose(self) -> None:
        self._shutdown()
        self._mark_closed()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(fd={self._fd}, closed={self._closed})"


class SerialTransport(FdTransport):
    """A serial port (``/dev/ttyACM0:921600``) opened with pyserial, 8N1, non-blocking."""

    def __init__(self, port: object, device: str) -> None:
        self._port = port
        self.device = device
        super().__init__(port.fileno(), close_fd=False)  # type: ignore[attr-defined]

    @classmethod
    async def open(cls, device: str, baud: int) -> SerialTransport:
        """Open ``device`` at ``baud``.

        Raises:
            TransportError: the device does not exist or cannot be configured.
        """
        import serial  # pyserial; imported here so UDP/TCP users do not need it

        try:
            port = serial.Serial(device, baud, timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError) as exc:
            msg = f"serial: cannot open {device} at {baud} baud: {exc}"
            raise TransportError(msg) from exc
        return cls(port, device)

    def _shutdown(self) -> None:
        super()._shutdown()
        self._port.close()  # type: ignore[attr-defined]


class PtyTransport(FdTransport):
    """The master side of a fresh pseudo-terminal; a peer opens :attr:`device` as a serial port."""

    def __init__(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo or line editing before the peer opens it
        self._slave_fd = slave
        self.device = os.ttyname(slave)
        # Holding the slave open keeps the master readable (no EIO) while no peer is attached.
        super().__init__(master, eof_closes=False)

    @classmethod
    async def open(cls) -> PtyTransport:
        return cls()

    def _shutdown(self) -> None:
        super()._shutdown()
        if self._slave_fd >= 0:
            os.close(self._slave_fd)
            self._slave_fd = -1
