"""docs/architecture.md stays true: its module table is current and every file it names exists."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"


def test_the_module_table_is_current() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "rooms.py"), "--check"], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr


def test_every_file_the_doc_names_exists() -> None:
    text = DOC.read_text(encoding="utf-8").split("<!-- rooms:begin")[0]
    named = set(re.findall(r"`((?:gcs|hil_sim|aerocommon|mavlink_dialect|gripper_node|scenarios|tests|docs|scripts)"
                           r"/[\w/.]*\w)`", text))
    missing = sorted(p for p in named if not (ROOT / p).exists())
    assert named and missing == []
