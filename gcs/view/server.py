"""The live view's web server (aiohttp), in the same asyncio loop as the flight.

Wire contract
-------------
* `GET /` the page, `GET /static/<file>` its assets (vendored, no CDN: the page works offline).
* `GET /ws` a WebSocket of JSON text messages: first `{"type": "scene", ...}` (gcs.view.scene), then
  `{"type": "tick", ...}` (gcs.view.feed.ViewFeed.snapshot) at `rate_hz` (10-20 Hz: what a person can
  see), and `{"type": "frame", "t_s", "seq", "jpeg": base64, "detections": [...]}` at `frame_rate_hz`
  while the camera delivers. Client-to-server messages are ignored.
* `POST /control` with JSON `{"action": "hold" | "land", "token": "..."}`: 403 without the right token,
  400 for an unknown action, 409 when the flight cannot take commands (replay, or over), else 200 and
  `{"ok": true, "message": ...}`. The token is random per start (secrets.token_urlsafe) and printed on
  the console; the page is read-only without it. The action goes to the flight's own abort path (the
  same as Ctrl-C).
* Listens on 127.0.0.1:8765 by default; any other address is the operator's explicit choice and the
  start-up line says so.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import hmac
import ipaddress
import json
import logging
import secrets
from collections.abc import Callable
from importlib import resources

from aiohttp import WSMsgType, web

from gcs.view.feed import SAMPLE_KEYS, FrameRecord, ViewCursor, ViewFeed, json_safe

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "ViewError", "ViewServer", "parse_listen"]

log = logging.getLogger(__name__)
DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
ACTIONS = ("hold", "land")
_STATIC = ("index.html", "app.js", "style.css")
_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css"}


class ViewError(RuntimeError):
    """The view cannot start (bad address, port in use)."""


def parse_listen(text: str | None) -> tuple[str, int]:
    """`HOST:PORT`, `HOST`, `:PORT` or `PORT` (IPv6 as `[::1]:PORT`) -> (host, port); None -> the default."""
    if text is None or text == "":
        return DEFAULT_HOST, DEFAULT_PORT
    host, port_text = text, ""
    if text.startswith("["):
        host, _, rest = text[1:].partition("]")
        port_text = rest.removeprefix(":")
    elif text.count(":") == 1:
        host, port_text = text.split(":")
    elif text.isdigit():
        host, port_text = "", text
    host = host or DEFAULT_HOST
    try:
        port = int(port_text) if port_text else DEFAULT_PORT
    except ValueError:
        msg = f"--view: port must be a number (got {port_text!r} in {text!r})"
        raise ViewError(msg) from None
    if not 0 <= port <= 65535:
        msg = f"--view: port must be in 0..65535 (got {port})"
        raise ViewError(msg)
    return host, port


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def encode_jpeg(frame: FrameRecord, quality: int = 70) -> str:
    """The frame's RGB as a base64 JPEG (OpenCV wants BGR)."""
    import cv2
    import numpy as np

    rgb = np.asarray(frame.rgb)
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [int(cv2.IMWRITE_JPEG_QUALITY), quality])
    if not ok:
        msg = f"JPEG encoding failed for frame {frame.seq}"
        raise ValueError(msg)
    return base64.b64encode(buf.tobytes()).decode("ascii")


async def _no_content(request: web.Request) -> web.Response:
    return web.Response(status=204)


class ViewServer:
    """Serves one feed. `control` (action -> message, raising RuntimeError when refused) enables the buttons.

    Args:
        feed: what to show.
        host, port: where to listen (port 0: an ephemeral port, see `port` after start).
        control: the flight's operator-command hook, or None (read-only: replay).
        token: the control token (default: a fresh random one).
        rate_hz, frame_rate_hz: snapshot and camera rates per browser.
    """

    def __init__(self, feed: ViewFeed, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *,
                 control: Callable[[str], str] | None = None, token: str | None = None,
                 rate_hz: float = 15.0, frame_rate_hz: float = 3.0) -> None:
        self.feed = feed
        self.host, self._port = host, port
        self.control = control
        self.token = token or secrets.token_urlsafe(16)
        self.rate_hz, self.frame_rate_hz = rate_hz, frame_rate_hz
        self._runner: web.AppRunner | None = None
        self._sockets: set[web.WebSocketResponse] = set()
        self._jpeg: tuple[int, str] | None = None  # (seq, base64): encode each frame once for all browsers
        self.control_log: list[tuple[str, int]] = []  # (action, HTTP status) for tests and the log
        self.encode_s = 0.0  # wall time spent in JSON/JPEG encoding (benchmarks)

    # -------------------------------------------------------------------------- lifecycle
    @property
    def port(self) -> int:
        return self._port

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        host = DEFAULT_HOST if host in ("0.0.0.0", "[::]") else host
        return f"http://{host}:{self._port}/"

    async def start(self) -> None:
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/favicon.ico", _no_content)
        app.router.add_get("/ws", self._ws)
        app.router.add_post("/control", self._control)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self._port)
        try:
            await site.start()
        except OSError as exc:
            await self._runner.cleanup()
            self._runner = None
            msg = f"--view: cannot listen on {self.host}:{self._port}: {exc.strerror or exc}"
            raise ViewError(msg) from exc
        if self._port == 0 and self._runner.addresses:  # an ephemeral port: the one the OS chose
            self._port = int(self._runner.addresses[0][1])

    def banner(self) -> str:
        """The start-up lines for the console: URL, token, and where it listens."""
        where = ("listening on loopback only" if _is_loopback(self.host) else
                 f"listening on {self.host}: reachable from other machines (you asked for it)")
        lines = [f"live view: {self.url}  ({where})"]
        if self.control is not None:
            lines.append(f"live view control token: {self.token}  (or open {self.url}#token={self.token})")
        return "\n".join(lines)

    async def aclose(self, flush_s: float = 0.3) -> None:
        """Let the browsers get the last snapshot, then close them and the listener."""
        if self._sockets and flush_s > 0:
            await asyncio.sleep(flush_s)
        for ws in list(self._sockets):
            with contextlib.suppress(Exception):
                await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None

    # ---------------------------------------------------------------------------- handlers
    async def _index(self, request: web.Request) -> web.StreamResponse:
        return self._file("index.html")

    async def _static(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        if name not in _STATIC:
            raise web.HTTPNotFound()
        return self._file(name)

    def _file(self, name: str) -> web.Response:
        body = resources.files("gcs.view").joinpath("static", name).read_bytes()
        ext = name[name.rfind("."):]
        return web.Response(body=body, content_type=_TYPES[ext], charset="utf-8",
                            headers={"Cache-Control": "no-cache"})

    async def _control(self, request: web.Request) -> web.Response:
        try:
            body = await request.json()
        except (json.JSONDecodeError, UnicodeDecodeError):
            body = None
        if not isinstance(body, dict):
            return self._answer("?", 400, "body must be JSON: {action, token}")
        action, token = str(body.get("action", "")), body.get("token")
        if not isinstance(token, str) or not hmac.compare_digest(token.encode(), self.token.encode()):
            return self._answer(action, 403, "control token missing or wrong: the page is read-only")
        if action not in ACTIONS:
            return self._answer(action, 400, f"unknown action {action!r} (one of {', '.join(ACTIONS)})")
        if self.control is None or self.feed.done:
            return self._answer(action, 409, "this flight takes no commands (replay, or it is over)")
        try:
            message = self.control(action)
        except RuntimeError as exc:
            return self._answer(action, 409, str(exc))
        return self._answer(action, 200, message)

    def _answer(self, action: str, status: int, message: str) -> web.Response:
        self.control_log.append((action, status))
        if status != 200:
            log.warning("view control %r refused (%d): %s", action, status, message)
        return web.json_response({"ok": status == 200, "message": message}, status=status)

    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=1 << 20)
        await ws.prepare(request)
        self._sockets.add(ws)
        sender = asyncio.create_task(self._send_loop(ws), name="view-ws-send")
        try:
            async for msg in ws:  # nothing to read; keeps the close handshake going
                if msg.type == WSMsgType.ERROR:
                    break
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender
            self._sockets.discard(ws)
        return ws

    async def _send_loop(self, ws: web.WebSocketResponse) -> None:
        loop = asyncio.get_running_loop()
        cursor = ViewCursor()
        scene = {**self.feed.scene, "type": "scene", "control": self.control is not None, "sample_keys": SAMPLE_KEYS}
        await ws.send_str(json.dumps(json_safe(scene)))
        period, frame_period = 1.0 / self.rate_hz, 1.0 / self.frame_rate_hz
        t_frame = -1e9
        done_sent = False
        while not ws.closed:
            t0 = loop.time()
            msg = json.dumps(self.feed.snapshot(cursor))
            frame_msg = None
            if t0 - t_frame >= frame_period:
                frame = self.feed.new_frame(cursor)
                if frame is not None:
                    t_frame = t0
                    frame_msg = self._frame_message(frame)
            self.encode_s += loop.time() - t0
            await ws.send_str(msg)
            if frame_msg is not None:
                await ws.send_str(frame_msg)
            if self.feed.done:
                if done_sent:  # one more tick after `done` carries the final events, then idle
                    await asyncio.sleep(0.5)
                    continue
                done_sent = True
            await asyncio.sleep(max(period - (loop.time() - t0), 0.0))

    def _frame_message(self, frame: FrameRecord) -> str | None:
        if self._jpeg is None or self._jpeg[0] != frame.seq:
            try:
                self._jpeg = (frame.seq, encode_jpeg(frame))
            except (ValueError, TypeError, IndexError) as exc:
                log.warning("view: %s", exc)
                return None
        h, w = (int(v) for v in frame.rgb.shape[:2])
        return json.dumps(json_safe({"type": "frame", "t_s": frame.t_s, "seq": frame.seq, "width": w, "height": h,
                                     "jpeg": self._jpeg[1], "detections": list(frame.detections)}))
