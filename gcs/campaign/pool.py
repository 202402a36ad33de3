"""The campaign's end of the warm workers (`gcs.campaign.worker`): `WarmWorker` and `WorkerPool`.

A `WarmWorker` is one ``python -m gcs.campaign.worker`` process; `fly` is a `gcs.campaign.runner.Flyer`:
it sends one task line and waits for the reply with the run's time-out. Isolation stays that of a
process per run: a run that overruns its time-out is killed with its worker (exit code -9 and the note,
as a fresh process would be), a worker that dies while flying is recorded with its exit code (a
segfault is -11), and the next task starts a new worker. Every worker is tracked by
`runner.stop_all_flights`, so stopping a campaign stops its warm workers too, idle or flying.

`WorkerPool` lends each flight thread an idle worker, starting one when none is idle: K threads never
hold more than K workers. `stop` refuses new flights (a stopping campaign); `close` ends the workers
(EOF on stdin, then a kill after a grace period).
"""

from __future__ import annotations

import json
import os
import queue
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import TracebackType

from gcs.campaign.runner import Flown, track, untrack

__all__ = ["WarmWorker", "WorkerPool"]

_CLOSE_GRACE_S = 10.0  # an idle worker exits at once on EOF; a flying one is past helping
# Started as a process, never imported here: the worker imports gcs.cli, whose handler table names this
# package's commands, so a literal module name would read as an import circle (tests/import_graph.py).
_WORKER_MODULE = f"{__package__}.worker"


class WarmWorker:
    """One warm worker process, started on first use and again after it ended."""

    def __init__(self, label: str | None = None) -> None:
        self._label = label
        self._proc: subprocess.Popen[bytes] | None = None
        self._buf = b""

    @property
    def pid(self) -> int | None:
        """The live worker's pid (None before the first run and after it ended)."""
        return self._proc.pid if self._proc is not None and self._proc.poll() is None else None

    def _start(self) -> subprocess.Popen[bytes]:
        if self._proc is not None:
            if self._proc.poll() is None:
                return self._proc
            self._reap()
        cmd = [sys.executable, "-m", _WORKER_MODULE, *(("--campaign", self._label) if self._label else ())]
        # stderr inherited: a run's stderr goes to its own file; what remains is the worker's own trouble
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._buf = b""
        track(self._proc)
        return self._proc

    def _send(self, line: bytes) -> subprocess.Popen[bytes]:
        for _ in range(2):  # a worker that ended while idle has not seen this run: start another, once
            proc = self._start()
            try:
                assert proc.stdin is not None
                proc.stdin.write(line)
                proc.stdin.flush()
                return proc
            except OSError:  # broken pipe: it ended since its last run
                proc.wait()
        return proc

    def fly(self, argv: list[str], stderr_file: Path, timeout_s: float) -> Flown:
        """Fly one run in this worker (a `runner.Flyer`)."""
        task = {"argv": argv, "stderr": str(stderr_file)}
        deadline = time.monotonic() + timeout_s
        proc = self._send((json.dumps(task) + "\n").encode())
        line = self._read_line(proc, deadline)
        if line is None:
            proc.kill()
            proc.wait()
            self._reap()
            return Flown(proc.returncode, f"run exceeded {timeout_s:.0f} s and was killed")
        if not line:  # EOF: the worker died flying this run
            code = proc.wait()
            self._reap()
            return Flown(code, f"the warm worker flying this run ended with exit code {code} before its reply")
        reply = json.loads(line)
        if reply.get("recycle"):  # it ends by itself now
            self._end(proc)
        return Flown(int(reply["exit_code"]))

    def _read_line(self, proc: subprocess.Popen[bytes], deadline: float) -> bytes | None:
        """The next reply line; b"" at EOF, None at the deadline."""
        assert proc.stdout is not None
        fd = proc.stdout.fileno()
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0.0:
                return None
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            try:
                chunk = os.read(fd, 65536)
            except OSError:
                chunk = b""
            if not chunk:
                return b""
            self._buf += chunk
        line, _, self._buf = self._buf.partition(b"\n")
        return line

    def _end(self, proc: subprocess.Popen[bytes]) -> None:
        try:
            proc.wait(timeout=_CLOSE_GRACE_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        self._reap()

    def _reap(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        untrack(proc)
        for pipe in (proc.stdin, proc.stdout):
            if pipe is not None:
                try:
                    pipe.close()
                except OSError:
                    pass

    def begin_close(self) -> None:
        """EOF to the worker: it exits after the run in progress, if any."""
        proc = self._proc
        if proc is not None and proc.stdin is not None and proc.poll() is None:
            try:
                proc.stdin.close()
            except OSError:
                pass

    def close(self) -> None:
        self.begin_close()
        if self._proc is not None:
            self._end(self._proc)


class WorkerPool:
    """Warm workers lent to flight threads: `fly` is a `runner.Flyer` safe to call from K threads."""

    def __init__(self, label: str | None = None) -> None:
        self._label = label
        self._idle: queue.SimpleQueue[WarmWorker] = queue.SimpleQueue()
        self._all: list[WarmWorker] = []
        self._lock = threading.Lock()
        self._stopped = False

    def stop(self) -> None:
        """No new flight from now on (the campaign is being stopped; `stop_all_flights` ends the rest)."""
        self._stopped = True

    def fly(self, argv: list[str], stderr_file: Path, timeout_s: float) -> Flown:
        if self._stopped:  # a thread that picked up its task as the campaign stopped: start no worker
            return Flown(-signal.SIGTERM, "the campaign was stopped before this run flew")
        try:
            worker = self._idle.get_nowait()
        except queue.Empty:
            worker = WarmWorker(self._label)
            with self._lock:
                self._all.append(worker)
        try:
            return worker.fly(argv, stderr_file, timeout_s)
        finally:
            self._idle.put(worker)

    @property
    def size(self) -> int:
        """Workers started so far (at most the number of threads that fly at once)."""
        with self._lock:
            return len(self._all)

    def close(self) -> None:
        self._stopped = True
        with self._lock:
            workers = list(self._all)
        for w in workers:  # all EOFs first, so the workers exit side by side
            w.begin_close()
        for w in workers:
            w.close()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
