"""Signing an operator can use: `run --signing-key BAD` stops before anything opens, the mission's
`link:` section can require signing (key path relative to the mission file, checked like the CLI's),
and the embedded simulator gets the same key, so an embedded flight is signed end to end (real UDP)."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs import cli
from gcs.composition import EmbeddedSimulator, sim_config, sim_signing
from gcs.flight.options import RunOptions
from gcs.link.connection import MavConnection
from gcs.mission.errors import MissionFileError
from gcs.mission.link_config import apply_signing, check_link
from gcs.mission.schema import load_mission
from mavlink_dialect.codec import SigningKeyError

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
KEY = bytes(range(32))


def _key(path: Path, mode: int = 0o600, data: bytes = KEY) -> Path:
    path.write_bytes(data)
    path.chmod(mode)
    return path


def _mission(tmp: Path, **link: Any) -> Path:
    data = yaml.safe_load(SHORT.read_text())
    if link:
        data["link"] = link
    path = tmp / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize(("case", "reason"), [
    ("missing", "cannot read"), ("world-readable", "unsafe permissions"), ("short", "32 raw bytes")])
def test_that_run_with_a_bad_key_exits_2_before_opening_anything(tmp_path: Path, capsys, case: str,
                                                                  reason: str) -> None:
    key = {"missing": tmp_path / "nope.key", "world-readable": _key(tmp_path / "k", 0o644),
           "short": _key(tmp_path / "s", data=b"short")}[case]
    log_dir = tmp_path / "log"
    rc = cli.main(["run", str(SHORT), "--connect", "udpin:127.0.0.1:0", "--signing-key", str(key),
                   "--log-dir", str(log_dir)])
    assert rc == 2
    err = capsys.readouterr().err
    assert f"signing key file {key}" in err and reason in err
    assert not log_dir.exists()  # nothing opened, nothing written


def test_that_a_mission_key_file_resolves_next_to_the_mission(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "keys").mkdir()
    _key(tmp_path / "keys" / "v.key")
    path = _mission(tmp_path, require_signing=True, signing_key_file="keys/v.key")
    monkeypatch.chdir("/")
    m = load_mission(path)
    given = RunOptions(path)
    merged = apply_signing(given, m.link, path)
    assert merged.signing_key == tmp_path / "keys" / "v.key" and merged.require_signing
    assert (given.signing_key, given.require_signing) == (None, False)  # a new copy; the given options stay


@pytest.mark.parametrize(("setup", "reason"), [
    ("missing", "cannot read"), ("unsafe", "unsafe permissions"), ("hex garbage", "64 hex characters")])
def test_that_validate_refuses_an_unusable_mission_key_file(tmp_path: Path, setup: str, reason: str) -> None:
    if setup == "unsafe":
        _key(tmp_path / "v.key", 0o640)
    elif setup == "hex garbage":
        _key(tmp_path / "v.key", data=b"z" * 64)
    path = _mission(tmp_path, signing_key_file="v.key")
    with pytest.raises(MissionFileError) as info:
        check_link(load_mission(path).link, path)
    assert info.value.path == "$.link.signing_key_file" and reason in info.value.rule
    assert cli.main(["validate", str(path)]) == 2


def test_that_required_signing_without_a_key_is_refused_and_the_cli_key_wins(tmp_path: Path, capsys) -> None:
    path = _mission(tmp_path, require_signing=True)
    assert cli.main(["run", str(path), "--log-dir", str(tmp_path / "log")]) == 2
    assert "no key" in capsys.readouterr().err and not (tmp_path / "log").exists()
    m = load_mission(path)
    cli_key = _key(tmp_path / "cli.key")
    merged = apply_signing(RunOptions(path, signing_key=cli_key), m.link, path)
    assert (merged.signing_key, merged.require_signing) == (cli_key, True)
    with pytest.raises(SigningKeyError):
        apply_signing(RunOptions(SHORT, require_signing=True), load_mission(SHORT).link, SHORT)


def test_that_an_unknown_link_key_is_refused(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match=r"\$\.link\.sign_me"):
        load_mission(_mission(tmp_path, sign_me=True))


async def test_that_the_embedded_simulator_gets_the_run_key(tmp_path: Path) -> None:
    """What `run MISSION --signing-key K` builds: the sim signs, and refuses what the GCS would not sign."""
    key = _key(tmp_path / "k")
    m = load_mission(SHORT)
    options = apply_signing(RunOptions(SHORT, signing_key=key), m.link, SHORT)
    cfg = sim_config(m, SHORT)
    assert cfg is not None
    signed = await MavConnection.open("udpin:127.0.0.1:0", signing_key=KEY, require_signed=True)
    unsigned = await MavConnection.open("udpin:127.0.0.1:0")
    sims = [EmbeddedSimulator(cfg, send_to=f"udpout:127.0.0.1:{c.transport.local_address[1]}", lockstep=False,
                              speed=1.0, seed=1, signing=sim_signing(options))  # what embedded_factory builds
            for c in (signed, unsigned)]
    try:
        for c in (signed, unsigned):
            c.start()
        for s in sims:
            await s.start()
        hb = await signed.wait_for("HEARTBEAT", None, 5.0)  # accepted only because the sim signs
        assert hb.get_srcSystem() == 1 and signed.codec.stats.unsigned_rejected == 0
        unsigned.send(unsigned.mav.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0))  # force-arm
        server = sims[1].server
        async with asyncio.timeout(5.0):
            while server.signing.rejected_unsigned == 0:
                unsigned.send(unsigned.mav.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0))
                await asyncio.sleep(0.05)
        assert not server.autopilot.commander.armed  # the unsigned force-arm never reached the autopilot
    finally:
        for s in sims:
            await s.aclose()
        await signed.aclose()
        await unsigned.aclose()


@pytest.mark.slow
def test_that_an_embedded_run_with_a_required_key_flies_signed_to_success(tmp_path: Path) -> None:
    key = _key(tmp_path / "k")
    path = _mission(tmp_path, require_signing=True, signing_key_file="k")
    summary = tmp_path / "s.json"
    proc = subprocess.run([sys.executable, "-m", "gcs", "run", str(path), "--log-dir", str(tmp_path / "log"),
                           "--summary", str(summary), "--lockstep"], capture_output=True, text=True, timeout=900,
                          cwd=ROOT, check=False, env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads(summary.read_text())
    assert s["success"] and key.is_file()
