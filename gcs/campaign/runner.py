"""One flight of a campaign: `fly_one(task)`, the function both engines call (in a thread or a Ray worker).

The flight runs in its own interpreter, ``python -m gcs run RUN_DIR/mission.yaml --seed S --summary ...
--log-dir RUN_DIR/log --no-plots`` (DESIGN.md CLI contract), so a flight that crashes or hangs cannot
take the campaign down: its exit code (0 success, 1 failed/aborted, 2 bad input, 3 link failure, negative
= killed by a signal) and summary are recorded like any other outcome. The run directory always keeps
the exact mission flown (`mission.yaml`, which re-flies the run alone with the printed command) and the
summary; the flight log (tlog, signal table) is deleted unless the campaign keeps logs.
"""

from __future__ import annotations

import json
import os
import secrets
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["RunResult", "RunTask", "fly_one", "refly_command", "stop_all_flights"]

STDERR_TAIL_CHARS = 2000

_LIVE: set[subprocess.Popen[str]] = set()  # flights in progress in this process (for stop_all_flights)
_LIVE_LOCK = threading.Lock()


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs: plain data, so it pickles to a Ray worker on another machine."""

    index: int
    seed: int
    params: dict[str, Any]
    mission: dict[str, Any]  # the mission mapping with the overrides already applied
    run_dir: str
    keep_logs: bool = False
    timeout_s: float = 3600.0
    header: str = ""  # comment written at the top of the run's mission.yaml


@dataclass
class RunResult:
    """What the store records for one finished run (the `runs` table of DESIGN.md)."""

    index: int
    seed: int
    params: dict[str, Any]
    exit_code: int
    summary: dict[str, Any] | None
    wall_s: float
    run_dir: str
    stderr_tail: str = ""
    host: str = field(default_factory=lambda: os.uname().nodename)

    @property
    def success(self) -> bool:
        return self.exit_code == 0 and bool(self.summary and self.summary.get("success"))

    @property
    def abort_kind(self) -> str | None:
        kind = (self.summary or {}).get("abort_kind")
        return str(kind) if kind else None

    @property
    def aborted_reason(self) -> str | None:
        if self.summary is None:
            return f"no summary (exit code {self.exit_code}): {self.stderr_tail.strip()[-300:]}"
        reason = self.summary.get("aborted_reason")
        return str(reason) if reason else None


def refly_command(run_dir: str | Path, seed: int) -> str:
    """The command line that flies one run of a campaign again, alone."""
    return f"aerograsp run {shlex.quote(str(Path(run_dir) / 'mission.yaml'))} --seed {seed}"


def fly_one(task: RunTask) -> RunResult:
    """Write the run's mission file, fly it in a subprocess, collect exit code and summary."""
    run_dir = Path(task.run_dir)
    log_dir = run_dir / "log"
    if run_dir.exists():  # a run that a killed campaign left unfinished: start it clean
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    mission_file = run_dir / "mission.yaml"
    body = yaml.safe_dump(task.mission, sort_keys=False, default_flow_style=None, width=120)
    mission_file.write_text(task.header + body, encoding="utf-8")
    # an attempt-unique name: a flight orphaned by a SIGKILLed campaign cannot overwrite this attempt's
    summary_tmp = run_dir / f"summary.{secrets.token_hex(4)}.json"
    summary_file = run_dir / "summary.json"
    cmd = [sys.executable, "-m", "gcs", "run", str(mission_file), "--seed", str(task.seed),
           "--summary", str(summary_tmp), "--log-dir", str(log_dir), "--no-plots"]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    with _LIVE_LOCK:
        _LIVE.add(proc)
    try:
        _, stderr = proc.communicate(timeout=task.timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, stderr = proc.communicate()
        stderr = (stderr or "") + f"\ncampaign: run exceeded {task.timeout_s:.0f} s and was killed"
    except BaseException:  # the campaign is being stopped (Ray cancel, Ctrl-C): take the flight with it
        proc.kill()
        raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)
    code = proc.returncode
    wall_s = time.monotonic() - t0
    stderr = stderr or ""
    (run_dir / "stderr.txt").write_text(stderr, encoding="utf-8")
    summary: dict[str, Any] | None = None
    try:
        loaded = json.loads(summary_tmp.read_text(encoding="utf-8"))
        summary = loaded if isinstance(loaded, dict) else None
        summary_tmp.replace(summary_file)
    except (OSError, ValueError):
        summary = None
    if not task.keep_logs:
        shutil.rmtree(log_dir, ignore_errors=True)
    return RunResult(index=task.index, seed=task.seed, params=task.params, exit_code=code, summary=summary,
                     wall_s=round(wall_s, 3), run_dir=str(run_dir), stderr_tail=stderr[-STDERR_TAIL_CHARS:])


def stop_all_flights(sig: int = signal.SIGTERM) -> int:
    """Signal every flight this process started (a campaign being stopped); returns how many."""
    with _LIVE_LOCK:
        live = list(_LIVE)
    for proc in live:
        if proc.poll() is None:
            proc.send_signal(sig)
    return len(live)
