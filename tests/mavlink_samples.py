"""Random instances of every dialect message, for the codec's fast-path tests."""

from __future__ import annotations

import random
import struct
from typing import Any

_INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767), "uint16_t": (0, 65535),
               "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
               "uint64_t": (0, 2**64 - 1), "uint8_t_mavlink_version": (0, 255)}


def _value(rng: random.Random, ftype: str, zero: bool) -> Any:
    if ftype == "char":
        return b"" if zero else b"x"
    if ftype in ("float", "double"):
        # float32 round-trip: the decoded value is what the wire holds
        return 0.0 if zero else struct.unpack("<f", struct.pack("<f", rng.uniform(-1e3, 1e3)))[0]
    lo, hi = _INT_RANGES[ftype]
    return 0 if zero else rng.randint(max(lo, 0), min(hi, 1000))


def random_message(cls: Any, rng: random.Random, zero: bool = False) -> Any:
    """An instance of ``cls`` with random field values (all zero: the payload is stripped to one byte)."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = lengths[name]
        if ftype == "char":
            args.append(b"" if zero else b"abc"[: max(1, min(3, n or 1))])
        elif n:
            args.append([_value(rng, ftype, zero) for _ in range(n)])
        else:
            args.append(_value(rng, ftype, zero))
    return cls(*args)
