"""One flight of a campaign: `fly_one(task)`, the function both engines call (in a thread or a Ray worker).

Every flight is the command ``gcs run RUN_DIR/mission.yaml --seed S --summary ... --log-dir RUN_DIR/log
--no-plots`` (DESIGN.md CLI contract), flown by a `Flyer` in a process of its own: by default a fresh
interpreter per run (`fly_fresh`, ``python -m gcs ...``), locally a warm worker that flies run after run
(`gcs.campaign.pool`, `gcs.campaign.worker`). Either way a flight that crashes or hangs cannot take the
campaign down: its exit code (0 success, 1 failed/aborted, 2 bad input, 3 link failure, negative = killed
by a signal), stderr and summary are recorded like any other outcome. The run directory always keeps
the exact mission flown (`mission.yaml`, which re-flies the run alone with the printed command), the
summary and `stderr.txt`; the flight log (tlog, signal table) is deleted unless the campaign keeps logs.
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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["Flown", "Flyer", "RunResult", "RunTask", "fly_fresh", "fly_one", "refly_command", "stderr_tail",
           "stop_all_flights", "track", "untrack"]

STDERR_TAIL_CHARS = 2000

_LIVE: set[subprocess.Popen[Any]] = set()  # flight and worker processes (for stop_all_flights)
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


@dataclass(frozen=True)
class Flown:
    """How one flight process ended: its exit code and a note for the stderr record (time-out, crash)."""

    exit_code: int
    note: str = ""


# One flight: `gcs` argv (``run MISSION --seed ...``), the file that takes its stderr, the time-out [s].
Flyer = Callable[[list[str], Path, float], Flown]


def fly_one(task: RunTask, flyer: Flyer | None = None) -> RunResult:
    """Write the run's mission file, fly it (a fresh subprocess unless ``flyer`` says otherwise: a warm
    worker, `gcs.campaign.pool`), collect exit code and summary."""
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
    argv = ["run", str(mission_file), "--seed", str(task.seed), "--summary", str(summary_tmp),
            "--log-dir", str(log_dir), "--no-plots"]
    stderr_file = run_dir / "stderr.txt"
    t0 = time.monotonic()
    flown = (flyer or fly_fresh)(argv, stderr_file, task.timeout_s)
    wall_s = time.monotonic() - t0
    if flown.note:
        with open(stderr_file, "a", encoding="utf-8") as fh:
            fh.write(f"\ncampaign: {flown.note}")
    summary: dict[str, Any] | None = None
    try:
        loaded = json.loads(summary_tmp.read_text(encoding="utf-8"))
        summary = loaded if isinstance(loaded, dict) else None
        summary_tmp.replace(summary_file)
    except (OSError, ValueError):
        summary = None
    if not task.keep_logs:
        shutil.rmtree(log_dir, ignore_errors=True)
    return RunResult(index=task.index, seed=task.seed, params=task.params, exit_code=flown.exit_code,
                     summary=summary, wall_s=round(wall_s, 3), run_dir=str(run_dir),
                     stderr_tail=stderr_tail(stderr_file))


def stderr_tail(path: Path, chars: int = STDERR_TAIL_CHARS) -> str:
    """The last ``chars`` characters of a run's stderr file ("" when it is missing)."""
    try:
        with open(path, "rb") as fh:
            fh.seek(max(0, fh.seek(0, os.SEEK_END) - 4 * chars))  # UTF-8: at most 4 bytes a character
            return fh.read().decode("utf-8", "replace")[-chars:]
    except OSError:
        return ""


def fly_fresh(argv: list[str], stderr_file: Path, timeout_s: float) -> Flown:
    """One flight in its own interpreter, ``python -m gcs ARGV`` (`--fresh-process`, and Ray's tasks)."""
    with open(stderr_file, "ab") as err:
        proc = subprocess.Popen([sys.executable, "-m", "gcs", *argv], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=err)
    track(proc)
    note = ""
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        note = f"run exceeded {timeout_s:.0f} s and was killed"
    except BaseException:  # the campaign is being stopped (Ray cancel, Ctrl-C): take the flight with it
        proc.kill()
        raise
    finally:
        untrack(proc)
    return Flown(proc.returncode, note)


def track(proc: subprocess.Popen[Any]) -> None:
    """A flight (or warm worker) process that `stop_all_flights` must reach."""
    with _LIVE_LOCK:
        _LIVE.add(proc)


def untrack(proc: subprocess.Popen[Any]) -> None:
    with _LIVE_LOCK:
        _LIVE.discard(proc)


def stop_all_flights(sig: int = signal.SIGTERM) -> int:
    """Signal every flight this process started (a campaign being stopped); returns how many."""
    with _LIVE_LOCK:
        live = list(_LIVE)
    for proc in live:
        if proc.poll() is None:
            proc.send_signal(sig)
    return len(live)
