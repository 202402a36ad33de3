"""`aerograsp signing setup`: SETUP_SIGNING to the simulator over real UDP, confirmed by its signed heartbeat."""

from __future__ import annotations

import hashlib
import stat
from pathlib import Path

import pytest

from gcs.cli import main as cli_main
from gcs.link import MavConnection
from gcs.link.provision import PASSPHRASE_ENV, fingerprint, provision
from hil_sim.server.server import SimServer
from mavlink_dialect.codec import key_from_passphrase, load_signing_key

KEY = key_from_passphrase("correct horse battery staple")


async def test_that_a_fresh_vehicle_takes_the_key_signs_with_it_and_refuses_a_second_one_from_udp() -> None:
    srv = SimServer(listen=["udpin:127.0.0.1:0"], camera_port=None, speed=2.0)
    await srv.start()
    url = f"udpout:127.0.0.1:{srv.udp_port(0)}"
    try:
        ok, text = await provision(url, KEY, timeout_s=6.0)
        assert ok, text
        assert f"now signs with key {fingerprint(KEY)}" in text
        assert srv.signing.active and srv.signing.key == KEY
        async with await MavConnection.open(url, signing_key=KEY, require_signed=True, peer_system_id=1) as conn:
            hb = await conn.wait_heartbeat(timeout_s=5)
            assert hb.get_signed()
        # signing is on now and UDP is not USB: another key is refused (the sim says so, the key stays)
        other = key_from_passphrase("someone else")
        ok, text = await provision(url, other, timeout_s=3.0, attempts=1)
        assert not ok and "did not sign" in text
        assert srv.signing.key == KEY
    finally:
        await srv.aclose()


def test_that_the_passphrase_key_is_saved_private_and_loads_for_signing_key(tmp_path: Path,
                                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(PASSPHRASE_ENV, "correct horse battery staple")
    out = tmp_path / "vehicle.key"
    # a bad URL is exit 2 before anything opens, but the key is derived and saved first only when the URL is good
    assert cli_main(["signing", "setup", "--connect", "udp://bogus", "--passphrase", "--save-key", str(out)]) == 2
    assert not out.exists()
    rc = cli_main(["signing", "setup", "--connect", "udpout:127.0.0.1:9", "--passphrase", "--save-key", str(out),
                   "--timeout", "0.3"])
    assert rc == 3  # nobody there: a link failure, after the key was saved
    assert stat.S_IMODE(out.stat().st_mode) == 0o600
    assert load_signing_key(out) == hashlib.sha256(b"correct horse battery staple").digest() == KEY
    assert cli_main(["signing", "setup", "--connect", "udpout:127.0.0.1:9", "--passphrase", "--save-key", str(out)]) == 2


def test_that_a_bad_key_file_is_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "k"
    bad.write_bytes(b"short")
    bad.chmod(0o600)
    assert cli_main(["signing", "setup", "--connect", "udpout:127.0.0.1:9", "--key", str(bad)]) == 2
