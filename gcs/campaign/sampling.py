"""Seeded draws for a campaign: run i of a campaign with seed S flies with seed S + i.

Everything a run gets is a function of its own seed, so any run can be re-drawn and re-flown alone:
each varied field has its own numpy Generator seeded from (run seed, crc32(field path)); adding or
removing a `--vary` therefore does not change the values drawn for the other fields. The simulator
gets the same run seed (`aerograsp run --seed`).
"""

from __future__ import annotations

import math
import zlib
from typing import Any

import numpy as np

from gcs.campaign.spec import JsonValue, VaryError, VarySpec, get_path, point

__all__ = ["DIGITS", "draw", "field_rng", "run_seed", "sample_run"]

DIGITS = 6  # floats are rounded so the run's mission YAML and params_json hold the exact value flown


def run_seed(campaign_seed: int, index: int) -> int:
    return campaign_seed + index


def field_rng(seed: int, field: str) -> np.random.Generator:
    """The generator for one field of one run (independent of the other fields)."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(field.encode())]))


def _round(x: float) -> float:
    return round(float(x), DIGITS)


def draw(spec: VarySpec, base: JsonValue, rng: np.random.Generator) -> JsonValue:
    """One value for ``spec``; ``base`` is the point a disk is centred on (ignored otherwise)."""
    d = spec.dist
    if d.kind == "uniform":
        lo, hi = d.numbers()
        return _round(rng.uniform(lo, hi))
    if d.kind == "normal":
        mean, std = d.numbers()
        return _round(rng.normal(mean, std))
    if d.kind == "choice":
        return d.args[int(rng.integers(len(d.args)))]
    if d.kind == "disk":  # uniform over the disk's area: r = R sqrt(u)
        (radius,) = d.numbers()
        r = radius * math.sqrt(rng.uniform())
        phi = rng.uniform(0.0, 2.0 * math.pi)
        if not isinstance(base, list):
            raise VaryError(f"--vary {spec.text}: disk needs a point (got {base!r})")
        x, y = point(base[:2], spec.name)
        return [_round(x + r * math.cos(phi)), _round(y + r * math.sin(phi)), *base[2:]]
    return d.args[0]


def sample_run(specs: list[VarySpec], effective: dict[str, Any], seed: int) -> dict[str, Any]:
    """``{field path: value}`` for the run with this seed; ``effective`` is the mission with defaults."""
    out: dict[str, Any] = {}
    for spec in specs:
        base = get_path(effective, spec.path)
        if spec.dist.kind == "disk" and spec.dist.around is not None:
            centre = get_path(effective, spec.dist.around)
            if not (isinstance(centre, list) and isinstance(base, list)):
                raise VaryError(f"--vary {spec.text}: disk centre and field must be points (got {centre!r}, {base!r})")
            base = [centre[0], centre[1], *base[2:]]
        out[spec.name] = draw(spec, base, field_rng(seed, spec.name))
    return out
