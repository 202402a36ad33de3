"""What `aerograsp identify` says while it flies: one line per step on stderr, a live status on a terminal.

Every event is a plain line on stderr (``identify: axis x (1/4): step +0.50 m/s for 4.0 s``,
``identify: axis x (1/4): fitted k 1.02, tau 0.50 s ...``; preflight's ``preflight: ...`` lines), so
a log or a pipe keeps them. On a terminal a transient status line (rich, as `aerograsp run`'s progress)
also shows where the current step is and what the vehicle does. stdout stays for the table and the
YAML snippet.
"""

from __future__ import annotations

import sys
from types import TracebackType
from typing import IO, Any

from gcs.sysid.fit import AxisFit

__all__ = ["Progress"]


class Progress:
    """Lines to `stream` (default stderr); a rich live status when `live` (default: `stream` is a terminal)."""

    def __init__(self, stream: IO[str] | None = None, *, live: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.lines: list[str] = []  # everything said (tests read it)
        self._live: Any = None
        self._console: Any = None
        if live if live is not None else bool(getattr(self.stream, "isatty", lambda: False)()):
            from rich.console import Console
            from rich.live import Live
            from rich.text import Text

            self._console = Console(file=self.stream, highlight=False)
            self._live = Live(Text(""), console=self._console, refresh_per_second=4, transient=True)

    def __enter__(self) -> Progress:
        if self._live is not None:
            self._live.start()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None

    def line(self, text: str) -> None:
        """One line as it is (e.g. ``preflight: ...``)."""
        self.lines.append(text)
        if self._live is not None:
            self._console.print(text, markup=False)
        else:
            print(text, file=self.stream, flush=True)

    def say(self, text: str) -> None:
        """One event: ``identify: TEXT``."""
        self.line(f"identify: {text}")

    def status(self, text: str) -> None:
        """The live status (terminals only; nothing is printed otherwise)."""
        if self._live is not None:
            from rich.text import Text

            self._live.update(Text(f"identify: {text}"))

    def step(self, axis: str, index: int, count: int, amplitude: float, hold_s: float) -> None:
        unit = "rad/s" if axis == "yaw" else "m/s"
        self.say(f"axis {axis} ({index}/{count}): step {amplitude:+.2f} {unit} for {hold_s:.1f} s")

    def fitted(self, fit: AxisFit, index: int, count: int) -> None:
        self.say(f"axis {fit.axis} ({index}/{count}): fitted k {fit.k:.2f}, tau {fit.tau_s:.3f} s, dead time "
                 f"{fit.dead_time_s:.3f} s, rms residual {fit.rms_residual:.4f}")
