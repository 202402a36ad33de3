"""Signing end to end: the simulator with a key (MAV_SIGN_CFG=1) over real UDP, a third-party pymavlink
client sending unsigned, forged (wrong key) and replayed arm commands and setpoints: all rejected,
counted and reported by STATUSTEXT, and the vehicle never arms or moves; a correctly signed one works.
Also: key files with unsafe permissions are refused, and SETUP_SIGNING over the trusted link installs a key.
"""

from __future__ import annotations

import asyncio
import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from pymavlink import mavutil

from hil_sim.server.server import SimServer
from hil_sim.server.signing import SIGN_NON_USB, SimSigning
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import SigningKeyError, load_signing_key

KEY = bytes(range(32))
FORGED = bytes(range(1, 33))
_ARM = 400  # MAV_CMD_COMPONENT_ARM_DISARM


def _client(port: int, key: bytes | None) -> mavutil.mavudp:
    c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                                   dialect="common")
    c.mav = mav.MAVLink(c, srcSystem=255, srcComponent=190)  # the aerograsp dialect, pymavlink's own class
    if key is not None:
        c.mav.signing.secret_key = key
        c.mav.signing.link_id = 1
        c.mav.signing.sign_outgoing = True
        c.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    return c


def _attack(c: mavutil.mavudp) -> None:
    c.mav.command_long_send(1, 1, _ARM, 0, 1, 21196, 0, 0, 0, 0, 0)  # force-arm
    c.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b0000_1111_1100_0111,
                                             0, 0, 0, 0, 0, -2.0, 0, 0, 0, 0, 0)
    c.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)  # DO_SET_MODE offboard


async def _pump(c: mavutil.mavudp | list[mavutil.mavudp], seconds: float, texts: list[str],
                until: Callable[[], bool] | None = None) -> None:
    """Read for ``seconds``; with ``until``, read until it holds (at most 10 s: a loaded machine is slow).

    The simulator's UDP link answers whichever client sent last, so a wait that expects its report
    reads every client that can (the forger's own codec, with its wrong key, raises on signed frames)."""
    end = time.monotonic() + (10.0 if until is not None else seconds)
    clients = c if isinstance(c, list) else [c]
    while time.monotonic() < end:
        for client in clients:
            while (m := client.recv_match(blocking=False)) is not None:
                if m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
        if until is not None and until():
            return
        await asyncio.sleep(0.02)


@pytest.mark.slow
async def test_that_unsigned_forged_and_replayed_frames_are_all_rejected_and_the_vehicle_never_moves() -> None:
    async with SimServer(listen=["udpin:127.0.0.1:0"], camera_port=None,
                         signing=SimSigning(KEY, mode=SIGN_NON_USB)) as srv:
        port = srv.udp_port(0)
        start = srv.sim.truth().position_m
        texts: list[str] = []
        unsigned, forged = _client(port, None), _client(port, FORGED)
        sent = 0
        for _ in range(10):
            _attack(unsigned)
            _attack(forged)
            sent += 6
            await _pump(unsigned, 0.1, texts)
        # replay: a frame signed with the right key, captured and sent again (and again)
        good = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        good.signing.secret_key, good.signing.sign_outgoing, good.signing.link_id = KEY, True, 2
        good.signing.timestamp = int((time.time() - 1420070400) * 100_000)
        captured = good.heartbeat_encode(6, 8, 0, 0, 0).pack(good)  # harmless: a GCS heartbeat
        arm = good.command_long_encode(1, 1, _ARM, 0, 1, 21196, 0, 0, 0, 0, 0)
        arm_frame = arm.pack(good)
        raw = _client(port, None)
        raw.write(captured)
        await _pump(raw, 0.2, texts)
        for _ in range(5):
            raw.write(captured)
            await _pump(raw, 0.05, texts)
            sent += 1
        await _pump([unsigned, raw], 1.5, texts, until=lambda: srv.signing.rejected >= sent
                    and any(t.startswith("Signing: rejected") for t in texts))
        ap = srv.autopilot
        assert ap is not None
        assert srv.signing.rejected == sent  # 100 % of the unsigned, forged and replayed frames
        assert srv.signing.rejected_unsigned == 30
        assert srv.signing.rejected_bad_signature == 30 + 5
        assert not ap.commander.armed
        end = srv.sim.truth().position_m
        assert max(abs(a - b) for a, b in zip(start, end, strict=True)) < 1e-3
        assert any(t.startswith("Signing: rejected") for t in texts), texts
        # the real operator's signed command is accepted (the link works); its replay is not
        raw.write(arm_frame)
        await _pump(raw, 0.3, texts)
        raw.write(arm_frame)
        await _pump(raw, 0.3, texts, until=lambda: srv.signing.rejected >= sent + 1)
        assert srv.signing.rejected == sent + 1


def test_that_key_files_with_unsafe_permissions_are_refused(tmp_path: Path) -> None:
    key = tmp_path / "k.key"
    key.write_text(KEY.hex())
    os.chmod(key, 0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        load_signing_key(key)
    os.chmod(key, 0o600)
    assert load_signing_key(key) == KEY
    key.write_bytes(b"x" * 5000)
    with pytest.raises(SigningKeyError, match="more than 1024"):
        load_signing_key(key)


def test_that_the_cli_refuses_an_unsafe_key_file_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from gcs.cli import main

    key = tmp_path / "k.key"
    key.write_bytes(KEY)
    os.chmod(key, 0o640)
    assert main(["sim", "--signing-key", str(key), "--listen", "udpin:127.0.0.1:0"]) == 2
    assert "unsafe permissions" in capsys.readouterr().err


async def test_that_setup_signing_over_the_trusted_link_installs_the_key() -> None:
    async with SimServer(listen=["udpin:127.0.0.1:0"], camera_port=None) as srv:
        assert not srv.signing.active
        port = srv.udp_port(0)
        c = _client(port, None)
        c.mav.setup_signing_send(1, 1, list(KEY), int((time.time() - 1420070400) * 100_000))
        await _pump(c, 0.3, [])
        assert srv.signing.active and srv.signing.key == KEY  # provisioning while signing is off
        before = srv.signing.rejected
        c.mav.setup_signing_send(1, 1, [0] * 32, 0)  # unsigned, now refused: cannot turn it off
        await _pump(c, 0.3, [])
        assert srv.signing.key == KEY
        assert srv.signing.rejected == before + 1
