"""Campaign progress: a rich bar on a TTY (runs done, success so far, ETA), nothing when piped."""

from __future__ import annotations

import sys
from types import TracebackType

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

__all__ = ["CampaignProgress"]


class CampaignProgress:
    def __init__(self, total: int, already_done: int, already_ok: int) -> None:
        self.done = already_done
        self.ok = already_ok
        self.enabled = sys.stderr.isatty()
        self._progress: Progress | None = None
        self._task: TaskID | None = None
        self._total = total

    def __enter__(self) -> CampaignProgress:
        if self.enabled:
            self._progress = Progress(
                TextColumn("campaign"), BarColumn(), MofNCompleteColumn(),
                TextColumn("[green]{task.fields[ok]}"), TimeElapsedColumn(), TextColumn("ETA"),
                TimeRemainingColumn(), console=Console(stderr=True), transient=False)
            self._progress.start()
            self._task = self._progress.add_task("runs", total=self._total, completed=self.done, ok=self._ok_text())
        return self

    def _ok_text(self) -> str:
        return f"success {self.ok}/{self.done}" if self.done else "success -"

    def advance(self, success: bool) -> None:
        self.done += 1
        self.ok += int(success)
        if self._progress is not None and self._task is not None:
            self._progress.update(self._task, advance=1, ok=self._ok_text())

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._progress is not None:
            self._progress.stop()
