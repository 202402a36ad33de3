"""Telemetry log (.tlog) writer: every MAVLink frame in and out, as it goes.

Format (MAVProxy / QGroundControl / MAVSDK): a sequence of records, each an 8-byte
big-endian unsigned UNIX timestamp in microseconds followed by the raw MAVLink frame
(signature included). The file is flushed after every record so a crash loses nothing.

pymavlink reads it with ``mavutil.mavlink_connection(path)``; our dialect's messages
decode once :func:`use_dialect_in_mavutil` has made mavutil use the aerograsp dialect.
From a shell: ``MAVLINK20=1 mavlogdump.py --show-types x.tlog`` lists the common
messages (the gripper ones show as unknown unless the dialect module is installed as
``pymavlink/dialects/v20/jamming_gripper.py``, then add ``--dialect jamming_gripper``).
"""

from __future__ import annotations

import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["TlogWriter", "use_dialect_in_mavutil"]

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append-as-you-go .tlog writer.

    Args:
        path: file to create (parent directories are created; an existing file is replaced).
        clock: UNIX time in seconds for the record stamps (default ``time.time``).
    """

    def __init__(self, path: str | Path, *, clock: Callable[[], float] = time.time) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: BinaryIO | None = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._clock = clock
        self.records = 0

    def write(self, frame: bytes, t_s: float | None = None, *, flush: bool = True) -> None:
        """Append one raw frame stamped ``t_s`` (UNIX seconds; default: now) and flush (unless the
        caller flushes once after a batch, e.g. every frame of one received datagram)."""
        if self._f is None:
            return
        stamp_us = int((self._clock() if t_s is None else t_s) * 1e6)
        self._f.write(_STAMP.pack(max(stamp_us, 0)) + frame)
        if flush:
            self._f.flush()
        self.records += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    @property
    def closed(self) -> bool:
        return self._f is None

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def use_dialect_in_mavutil() -> None:
    """Make ``pymavlink.mavutil`` decode with the aerograsp dialect (MAVLink 2).

    Registers the module as ``pymavlink.dialects.v20.jamming_gripper`` (so
    ``mavlink_connection(..., dialect="jamming_gripper")`` works with ``MAVLINK20=1``) and
    selects it as mavutil's current dialect (so a plain ``mavlink_connection(path)`` works).
    """
    import pymavlink.dialects.v20 as v20
    from pymavlink import mavutil

    from mavlink_dialect import jamming_gripper

    sys.modules["pymavlink.dialects.v20.jamming_gripper"] = jamming_gripper
    v20.jamming_gripper = jamming_gripper
    mavutil.mavlink = jamming_gripper
    mavutil.current_dialect = "jamming_gripper"
