"""`python -m gcs.campaign.worker`: a warm flight process that flies campaign runs one after another.

Protocol, one JSON object per line (`gcs.campaign.pool` is the other end):

    stdin   <- {"argv": ["run", "RUN_DIR/mission.yaml", "--seed", "S", ...], "stderr": "RUN_DIR/stderr.txt"}
    stdout  -> {"exit_code": N, "recycle": false}

Each run is ``gcs.cli.main(argv)`` in this interpreter: the code path of a fresh ``python -m gcs run``, so
it writes its summary and log the same way and returns the same exit code; while it flies, fd 2 (stderr,
C libraries included) goes to the run's stderr file. What stays warm is what costs a fresh process its
start: the imports (pybullet, CasADi, alpaqa, OpenCV, ~1.5 s) and the MPC's built OCP (`gcs.mpc.ocp`
caches it per formulation, ~0.4 s). Everything with state is built per run by the run itself: the
simulator (pybullet client, world, EGL plugin, its seeded RNGs), the link and its ports, the event loop,
the MPC's solver, the log; nothing in `gcs` or `hil_sim` draws from the global `random` or numpy RNGs.
Between runs the worker collects garbage (a pybullet client left unreferenced disconnects now, not
during the next run) and each run sees a fresh warnings registry (a warning shows in every run's
stderr, as it would in a fresh process). A run that raised (which ends a fresh process with a traceback
and code 1) ends the worker after its reply (``recycle``): what such a run left behind is unknown.

fds 0 and 1 are /dev/null while a run flies (the protocol uses duplicates of them), so a flight can
neither read the next task nor write into the replies. EOF on stdin ends the worker (exit 0). Command-line
arguments (``--campaign DIR``) only label the process, so `ps` shows which campaign a worker serves.
"""

from __future__ import annotations

import gc
import json
import os
import sys
import traceback
import warnings
from pathlib import Path
from typing import TextIO

__all__ = ["fly_in_process", "main", "serve"]


def _exit_code(code: object) -> int:
    """What the interpreter exits with for ``SystemExit(code)``."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def _fly(argv: list[str]) -> tuple[int, bool]:
    from gcs.cli import main  # warm after the first run: the flight's heavy imports stay loaded

    try:
        with warnings.catch_warnings():  # this run's filters, and a fresh "already shown" registry
            return int(main(argv)), False
    except SystemExit as exc:  # argparse's usage errors, exactly as `python -m gcs` would exit
        return _exit_code(exc.code), False
    except BaseException:  # what ends a fresh process with a traceback (and code 1)
        traceback.print_exc()
        return 1, True


def fly_in_process(argv: list[str], stderr_file: Path) -> tuple[int, bool]:
    """One run with fd 2 on ``stderr_file``: (exit code, whether this worker must end after it)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(stderr_file, "ab") as fh:
            os.dup2(fh.fileno(), 2)
        try:
            return _fly(argv)
        finally:
            gc.collect()  # this run's leftovers end now, their last words in this run's file
            sys.stdout.flush()
            sys.stderr.flush()
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def serve(tasks: TextIO, replies: TextIO) -> int:
    """Fly each task line, reply with its exit code; return at EOF or after a run that asks to recycle."""
    for line in tasks:
        if not line.strip():
            continue
        task = json.loads(line)
        code, recycle = fly_in_process([str(a) for a in task["argv"]], Path(task["stderr"]))
        replies.write(json.dumps({"exit_code": code, "recycle": recycle}) + "\n")
        replies.flush()
        if recycle:
            break
    return 0


def main() -> int:
    tasks = os.fdopen(os.dup(0), "r", encoding="utf-8")
    replies = os.fdopen(os.dup(1), "w", encoding="utf-8")
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 0)
    os.dup2(devnull, 1)
    os.close(devnull)
    try:
        return serve(tasks, replies)
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group; the campaign stops its workers
        return 1
    except BrokenPipeError:  # the campaign is gone
        return 1


if __name__ == "__main__":
    sys.exit(main())
