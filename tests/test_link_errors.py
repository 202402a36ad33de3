"""Every bad `--connect` form and dead device is a clean exit: 2 before anything opens, 3 with a complete log.

Table-driven over `aerograsp run` and `aerograsp identify` in a subprocess (the real entry point): the exit
code, no traceback on stderr, and for exit 3 a summary with `abort_kind` `link_lost` and the reason.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "parking_garage.yaml"


def _closed_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # closed again: a connect is refused


BAD_FORMS = ["udp://bogus", "udpin:0.0.0.0:99999", "tcp:nohostport", "bogus", "udpout:127.0.0.1:-1", ""]


def _aerograsp(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gcs", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("url", BAD_FORMS)
def test_that_a_bad_url_is_exit_2_before_anything_opens(url: str, tmp_path: Path) -> None:
    log_dir = tmp_path / "log"
    for argv in (["run", str(MISSION), "--connect", url, "--log-dir", str(log_dir), "--no-plots"],
                 ["identify", "--connect", url]):
        p = _aerograsp(*argv)
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr and "--connect" in p.stderr
    assert not log_dir.exists()


@pytest.mark.parametrize("url", ["/dev/ttyNOPE:57600", "serial:///dev/ttyNOPE:921600", "tcp:127.0.0.1:{closed}",
                                 "udpin:192.0.2.1:14540"])
def test_that_a_transport_that_cannot_open_is_exit_3_with_a_complete_log(url: str, tmp_path: Path) -> None:
    url = url.format(closed=_closed_tcp_port())
    log_dir = tmp_path / "log"
    p = _aerograsp("run", str(MISSION), "--connect", url, "--log-dir", str(log_dir), "--no-plots")
    assert p.returncode == 3, p.stderr
    assert "Traceback" not in p.stderr and "link failure" in p.stderr
    summary = json.loads((log_dir / "summary.json").read_text())
    assert summary["abort_kind"] == "link_lost" and summary["aborted_reason"].startswith("link failure: ")
    events = [json.loads(line) for line in (log_dir / "events.jsonl").read_text().splitlines()]
    assert events[-1]["kind"] == "abort" and events[-1]["abort_kind"] == "link_lost"
    # identify asks for confirmation before it opens a link it would fly (issue 23 item 6); confirmed, a dead
    # transport is the same clean exit 3
    p = _aerograsp("identify", "--connect", url, "--yes-it-flies")
    assert p.returncode == 3 and "Traceback" not in p.stderr and "link failure" in p.stderr, p.stderr
