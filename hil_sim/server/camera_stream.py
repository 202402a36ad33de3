"""The simulator's camera stream: a local TCP server that sends RGB-D frames to the GCS.

Protocol (TCP on 127.0.0.1, default port 5601; all integers little-endian):

- Client -> server: fixed 16-byte requests (`REQUEST_STRUCT`, coded in `aerocommon.camera.wire`):

      offset size type     field
      0      4    char[4]  magic b"AGCQ"
      4      2    u16      version (1)
      6      2    u16      command: 1 = START streaming, 2 = STOP streaming
      8      4    f32      rate_hz wanted (0 = the camera's configured rate); frames are thinned
                           per client in vehicle time to at most this rate
      12     4    u32      reserved (0)

- Server -> client: camera frames back to back, each a 72-byte header, then the RGB payload
  (u8 R, G, B per pixel, rows top to bottom), then the depth payload (u16 z-depth along the
  optical axis in depth units, 0 = invalid; the unit is 1 mm). Coded once, in
  `aerocommon.camera.wire` (`encode_frame`, `FrameHeader.unpack`, `decode_frame`), for both ends:

      offset size type     field
      0      4    char[4]  magic b"AGCF"
      4      2    u16      version (1)
      6      2    u16      header size (72; readers skip extra bytes of later versions)
      8      8    u64      t_us: capture time in vehicle time [us]
      16     4    u32      seq: +1 per rendered frame
      20     2    u16      width [px]
      22     2    u16      height [px]
      24     32   4 x f64  fx, fy, cx, cy [px] (pixel centres at integers, (0, 0) top-left)
      56     4    f32      depth unit [m] (0.001)
      60     1    u8       rgb format (1 = RGB8)
      61     1    u8       depth format (1 = Z16)
      62     2    u16      reserved (0)
      64     4    u32      rgb payload size [bytes] = width * height * 3
      68     4    u32      depth payload size [bytes] = width * height * 2

The server renders nothing by itself: the simulation loop asks `wants_frames()` and renders
only while at least one client has sent START (so flight phases without perception run at the
no-camera speed), then hands the frame to `publish(frame)` (never blocks: a slow client's queue
keeps only the newest frames) or `await send(frame)` (waits for queue room: for lockstep runs,
where dropping frames would make the run depend on machine speed). Bad requests close that
client's connection with a log line; the server keeps running.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from dataclasses import dataclass, field

from aerocommon.camera.wire import (
    CMD_START,
    CMD_STOP,
    REQUEST_STRUCT,
    CameraFrame,
    FrameDecodeError,
    decode_request,
    encode_frame,
    encode_request,
)

__all__ = ["CMD_START", "CMD_STOP", "DEFAULT_PORT", "CameraStreamServer", "encode_request"]

log = logging.getLogger(__name__)

DEFAULT_PORT = 5601
_STALLED_CLIENT_S = 10.0  # lockstep: a client whose queue stays full this long (wall time) gets no more frames


@dataclass(eq=False)  # identity hash: clients live in a set
class _Client:
    name: str
    queue: asyncio.Queue[tuple[int, bytes]]
    streaming: bool = False
    min_period_us: int = 0
    last_t_us: int | None = None
    space: asyncio.Event = field(default_factory=asyncio.Event)

    def due(self, t_us: int) -> bool:
        # 0.5 ms of slack so frames at the requested rate (33333/33334 us apart) are not thinned.
        return self.last_t_us is None or t_us - self.last_t_us >= self.min_period_us - 500


class CameraStreamServer:
    """Serves camera frames to clients that ask for them.

    Args:
        host: address to listen on (keep it local: the stream is not authenticated).
        port: TCP port; 0 picks a free one (see `port` after `start`).
        queue_frames: frames buffered per client before the oldest is dropped (publish) or the
            sender waits (send).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, queue_frames: int = 2) -> None:
        self._host = host
        self._port = port
        self._queue_frames = queue_frames
        self._server: asyncio.Server | None = None
        self._clients: set[_Client] = set()
        self.frames_sent = 0
        self.frames_dropped = 0
        self.frames_withdrawn = 0  # queued frames a STOP dropped before they were sent (issue 27)

    @property
    def port(self) -> int:
        """The port actually listened on."""
        if self._server is None or not self._server.sockets:
            return self._port
        return int(self._server.sockets[0].getsockname()[1])

    async def start(self) -> None:
        """Start listening."""
        self._server = await asyncio.start_server(self._handle, self._host, self._port)
        log.info("camera stream listening on tcp:%s:%d", self._host, self.port)

    async def aclose(self) -> None:
        """Stop listening and drop every client."""
        if self._server is not None:
            self._server.close()
            with contextlib.suppress(Exception):
                await self._server.wait_closed()
            self._server = None

    async def __aenter__(self) -> CameraStreamServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def wants_frames(self) -> bool:
        """True while at least one client has asked for the stream."""
        return any(c.streaming for c in self._clients)

    def publish(self, frame: CameraFrame) -> None:
        """Queue a frame to every streaming client; never blocks (a full queue drops its oldest)."""
        data: bytes | None = None
        for c in self._clients:
            if not c.streaming or not c.due(frame.t_us):
                continue
            data = data if data is not None else encode_frame(frame)
            if c.queue.full():
                c.queue.get_nowait()
                self.frames_dropped += 1
            c.queue.put_nowait((frame.t_us, data))
            c.last_t_us = frame.t_us

    async def send(self, frame: CameraFrame) -> bool:
        """Queue a frame to every streaming client, waiting for room instead of dropping; whether any
        client took it (the lockstep echo counts only frames that will be sent)."""
        data: bytes | None = None
        queued = False
        for c in list(self._clients):
            if not c.streaming or not c.due(frame.t_us):
                continue
            data = data if data is not None else encode_frame(frame)
            while c.queue.full() and c in self._clients and c.streaming:
                c.space.clear()
                try:
                    await asyncio.wait_for(c.space.wait(), _STALLED_CLIENT_S)
                except TimeoutError:  # it stopped reading (its reader died): never hold the simulation for it
                    log.warning("camera stream: client %s read nothing for %g s; it no longer gets frames",
                                c.name, _STALLED_CLIENT_S)
                    c.streaming = False
                    self._withdraw(c)
            if c in self._clients and c.streaming:
                c.queue.put_nowait((frame.t_us, data))
                c.last_t_us = frame.t_us
                queued = True
        return queued

    def _withdraw(self, client: _Client) -> None:
        """Drop the frames queued for `client` and not sent: no longer in the lockstep echo's count."""
        while not client.queue.empty():
            client.queue.get_nowait()
            self.frames_withdrawn += 1

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        client = _Client(
            name=f"{peer[0]}:{peer[1]}" if peer else "?", queue=asyncio.Queue(self._queue_frames)
        )
        self._clients.add(client)
        log.info("camera stream: client %s connected", client.name)
        sender = asyncio.create_task(self._send_loop(client, writer))
        try:
            while True:
                data = await reader.readexactly(REQUEST_STRUCT.size)
                try:
                    req = decode_request(data)
                except FrameDecodeError as exc:
                    log.warning("camera stream: client %s: %s; closing its connection", client.name, exc)
                    break
                if req.command == CMD_START:
                    client.min_period_us = int(1e6 / req.rate_hz) if req.rate_hz > 0.0 else 0
                    client.streaming = True
                else:
                    client.streaming = False
                    self._withdraw(client)  # STOP means stop: drop what is not sent yet
                client.space.set()
                log.info(
                    "camera stream: client %s %s", client.name, "started" if client.streaming else "stopped"
                )
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            self._clients.discard(client)
            client.streaming = False
            client.space.set()
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, ConnectionError):
                await sender
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
            log.info("camera stream: client %s disconnected", client.name)

    async def _send_loop(self, client: _Client, writer: asyncio.StreamWriter) -> None:
        while True:
            _, data = await client.queue.get()
            client.space.set()
            writer.write(data)
            await writer.drain()
            self.frames_sent += 1
