"""Live view (issue 17): the aiohttp server on 127.0.0.1 (real sockets, a real aiohttp client)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import aiohttp
import numpy as np
import pytest

from aerocommon.constants import ExitCode
from gcs import cli
from gcs.view.feed import SAMPLE_KEYS, ViewFeed
from gcs.view.replay import ViewOptions, view
from gcs.view.server import DEFAULT_PORT, ViewError, ViewServer, parse_listen


@pytest.mark.parametrize(("text", "expected"), [
    (None, ("127.0.0.1", DEFAULT_PORT)), ("", ("127.0.0.1", DEFAULT_PORT)), ("9000", ("127.0.0.1", 9000)),
    (":9000", ("127.0.0.1", 9000)), ("0.0.0.0:8000", ("0.0.0.0", 8000)), ("localhost", ("localhost", DEFAULT_PORT)),
    ("[::1]:8001", ("::1", 8001)),
])
def test_that_listen_addresses_parse(text: str | None, expected: tuple[str, int]) -> None:
    assert parse_listen(text) == expected


@pytest.mark.parametrize("text", ["host:port", "127.0.0.1:70000"])
def test_that_a_bad_listen_address_is_refused_by_name(text: str) -> None:
    with pytest.raises(ViewError, match="--view"):
        parse_listen(text)


class _Flight:
    """The flight's side of the control hook: records what the server forwarded."""

    def __init__(self) -> None:
        self.actions: list[str] = []

    def __call__(self, action: str) -> str:
        self.actions.append(action)
        return f"{action} requested"


async def _started(feed: ViewFeed, **kw: Any) -> ViewServer:
    srv = ViewServer(feed, "127.0.0.1", 0, **kw)
    await srv.start()
    return srv


async def test_that_the_page_and_its_assets_are_served() -> None:
    srv = await _started(ViewFeed())
    try:
        async with aiohttp.ClientSession() as s:
            async with s.get(srv.url) as r:
                assert r.status == 200 and "aerograsp live view" in await r.text()
            for name, kind in (("app.js", "javascript"), ("style.css", "css")):
                async with s.get(f"{srv.url}static/{name}") as r:
                    assert r.status == 200 and kind in r.headers["Content-Type"]
            async with s.get(f"{srv.url}static/../server.py") as r:
                assert r.status == 404
    finally:
        await srv.aclose()


async def test_that_the_websocket_sends_the_scene_then_decimated_ticks_and_frames() -> None:
    feed = ViewFeed(scene={"mission": "m", "obstacles": []}, history_hz=20.0)
    for k in range(100):
        feed.push_row({"t_s": k * 0.01, "phase": "approach", "x_m": float(k), "y_m": 0.0})
    rgb = np.zeros((24, 32, 3), dtype=np.uint8)
    rgb[:, :, 1] = 200
    feed.push_frame(0.5, 3, rgb, [{"u_px": 16.0, "v_px": 12.0, "accepted": True}])
    srv = await _started(feed, rate_hz=20.0, frame_rate_hz=20.0)
    try:
        async with aiohttp.ClientSession() as s, s.ws_connect(f"{srv.url}ws") as ws:
            scene = json.loads((await ws.receive()).data)
            assert scene["type"] == "scene" and scene["mission"] == "m" and scene["control"] is False
            assert scene["sample_keys"] == list(SAMPLE_KEYS)
            tick = json.loads((await ws.receive()).data)
            assert tick["type"] == "tick" and len(tick["samples"]) == 20 and tick["state"]["x_m"] == 99.0
            frame = json.loads((await ws.receive()).data)
            assert frame["type"] == "frame" and frame["seq"] == 3 and frame["width"] == 32
            assert frame["detections"][0]["accepted"] is True
            import base64

            import cv2

            img = cv2.imdecode(np.frombuffer(base64.b64decode(frame["jpeg"]), np.uint8), cv2.IMREAD_COLOR)
            assert img.shape == (24, 32, 3) and img[:, :, 1].mean() > 150  # green stays green (RGB -> BGR)
            feed.push_row({"t_s": 1.0, "phase": "approach", "x_m": 100.0})
            tick = json.loads((await ws.receive()).data)
            assert [s[1 + SAMPLE_KEYS.index("x_m")] for s in tick["samples"]] == [100.0]
    finally:
        await srv.aclose()


async def test_that_control_needs_the_token_and_a_known_action() -> None:
    flight = _Flight()
    feed = ViewFeed()
    srv = await _started(feed, control=flight, token="s3cret")
    try:
        async with aiohttp.ClientSession() as s:
            async def post(body: Any) -> tuple[int, dict[str, Any]]:
                async with s.post(f"{srv.url}control", data=json.dumps(body)) as r:
                    return r.status, await r.json()

            assert (await post({"action": "land"}))[0] == 403
            assert (await post({"action": "land", "token": "guess"}))[0] == 403
            assert (await post("land"))[0] == 400
            assert (await post({"action": "flip", "token": "s3cret"}))[0] == 400
            assert flight.actions == []
            status, body = await post({"action": "hold", "token": "s3cret"})
            assert status == 200 and body == {"ok": True, "message": "hold requested"}
            assert (await post({"action": "land", "token": "s3cret"}))[0] == 200
            assert flight.actions == ["hold", "land"]
            feed.finish()
            assert (await post({"action": "land", "token": "s3cret"}))[0] == 409
    finally:
        await srv.aclose()


async def test_that_a_read_only_server_refuses_control_even_with_its_token() -> None:
    srv = await _started(ViewFeed())
    try:
        async with aiohttp.ClientSession() as s:
            async with s.post(f"{srv.url}control", json={"action": "land", "token": srv.token}) as r:
                assert r.status == 409
        assert "token" not in srv.banner()
    finally:
        await srv.aclose()


async def test_that_a_busy_port_is_a_clear_error_and_the_banner_says_where_it_listens() -> None:
    srv = await _started(ViewFeed(), control=_Flight())
    try:
        assert "loopback only" in srv.banner() and srv.token in srv.banner()
        other = ViewServer(ViewFeed(), "127.0.0.1", srv.port)
        with pytest.raises(ViewError, match=f"cannot listen on 127.0.0.1:{srv.port}"):
            await other.start()
        assert "reachable from other machines" in ViewServer(ViewFeed(), "0.0.0.0", 1).banner()
    finally:
        await srv.aclose()


def test_that_view_options_are_the_parsed_command_line(tmp_path: Path) -> None:
    ns = cli.build_parser().parse_args(["view", str(tmp_path), "--speed", "4", "--listen", ":9001"])
    assert ViewOptions.from_namespace(ns) == ViewOptions(tmp_path, 4.0, ":9001")
    assert ViewOptions.from_namespace(cli.build_parser().parse_args(["view", str(tmp_path)])).speed == 1.0


def test_that_viewing_what_is_not_a_flight_log_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["view", str(tmp_path)]) == ExitCode.BAD_INPUT
    assert f"{tmp_path / 'mission.yaml'}: not found" in capsys.readouterr().err
    assert view(ViewOptions(tmp_path, speed=0.0)) == ExitCode.BAD_INPUT  # checked before the log is read
    assert "--speed must be > 0" in capsys.readouterr().err
