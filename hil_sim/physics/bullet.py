"""pybullet, imported and driven with its C-level banners kept off the console (and in the log at DEBUG).

pybullet's C code writes straight to file descriptors 1 and 2, past Python's `sys.stdout`: "pybullet
build time: ..." when the module is imported, "EGL device choice ..." / "Loaded EGL ..." when the EGL
renderer plugin loads, "Destroy EGL OpenGL window." when it unloads. A ground-station console should
show the flight, not these, so every physics module imports pybullet from here
(``from hil_sim.physics.bullet import p``) and wraps the plugin calls in `c_output_to_log`: for the
duration of the block fds 1 and 2 point at a temporary file, whose text is then logged at DEBUG on
the ``hil_sim.physics.bullet`` logger. Python-level output in that window goes the same way, so keep
the blocks to the one C call.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from collections.abc import Iterator

__all__ = ["c_output_to_log", "p"]

_log = logging.getLogger(__name__)


def _open_fds() -> list[int]:
    """Those of fds 1 and 2 that are open (a daemon may have closed them)."""
    out = []
    for fd in (1, 2):
        try:
            os.fstat(fd)
        except OSError:
            continue
        out.append(fd)
    return out


@contextlib.contextmanager
def c_output_to_log(what: str) -> Iterator[None]:
    """Capture what C code writes to fds 1 and 2 inside the block; log it at DEBUG, tagged with `what`."""
    fds = _open_fds()
    if not fds:
        yield
        return
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    with tempfile.TemporaryFile() as sink:
        saved = [os.dup(fd) for fd in fds]
        try:
            for fd in fds:
                os.dup2(sink.fileno(), fd)
            yield
        finally:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            for fd, old in zip(fds, saved, strict=True):
                os.dup2(old, fd)
                os.close(old)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace").strip()
            if text:
                _log.debug("%s printed: %s", what, text)


with c_output_to_log("import pybullet"):
    import pybullet as p  # noqa: E402  (the banner is printed by the C module's init)
