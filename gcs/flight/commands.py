"""`aerograsp validate` and `aerograsp run` handlers on typed options (the root parses; these return exit codes).

The `sim:` section is the simulator's business: the composition root (`gcs.composition`) passes
the hook that validates it (`resolve_sim`, raising `MissionFileError` at `$.sim...`) and, for
`describe`, the few facts about it that the summary prints (`SimFacts`).
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from aerocommon.constants import ExitCode
from gcs.flight.options import RunOptions
from gcs.mission.errors import MissionFileError
from gcs.mission.link_config import apply_signing, check_link
from gcs.mission.schema import Mission, load_mission
from mavlink_dialect.codec import SigningKeyError

__all__ = ["SimFacts", "describe", "run_main", "validate_main"]

S = TypeVar("S")


@dataclass(frozen=True, slots=True)
class SimFacts:
    """What `describe` prints about a mission's simulated world."""

    solids: int  # static obstacles of the simulated world
    payload_truth_m: tuple[float, float, float]  # where the simulator places the payload, ENU [m]


def describe(m: Mission, path: Path | str, sim: SimFacts | None = None) -> str:
    """A readable multi-line summary of a valid mission (`sim`: facts of its validated `sim:` section)."""
    hx, hy, hz = m.home.position_m
    px, py, pz = m.payload.position_m
    dx, dy = m.dropoff.center_m
    legs = [(hx, hy), *m.route.approach_via_m, (px, py), *m.route.transit_via_m, (dx, dy),
            *m.route.return_via_m, (hx, hy)]
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(legs))
    lines = [
        f"{path}: mission {m.name!r} (version {m.version}) is valid",
        f"  home        ({hx:.2f}, {hy:.2f}, {hz:.2f}) m, yaw {m.home.yaw_rad:.2f} rad",
        f"  payload     ~({px:.2f}, {py:.2f}, {pz:.2f}) m +-{m.payload.uncertainty_m} m, {m.payload.shape} "
        f"{m.payload.size_m[0]}x{m.payload.size_m[1]} m, {m.payload.mass_kg} kg, {m.payload.color}",
        f"  drop-off    ({dx:.2f}, {dy:.2f}) m, radius {m.dropoff.radius_m} m",
        f"  obstacles   {len(m.obstacles)} ellipses (inflated by r_B = {m.vehicle.body_radius_m} m)",
        f"  flight      take-off {m.flight.takeoff_altitude_m} m, cruise {m.flight.cruise_altitude_m} m at "
        f"{m.flight.cruise_speed_m_s} m/s, safety altitude {m.flight.safety_altitude_m} m",
        f"  grasp       {m.grasp.nominal_force_n} N nominal, {m.grasp.max_attempts} attempt(s)",
        f"  route       {len(legs) - 1} legs, {length:.1f} m in the plane",
    ]
    if sim is None:
        lines.append("  sim         none (real vehicle only: use --connect)")
    else:
        tx, ty, tz = sim.payload_truth_m
        lines.append(f"  sim         {sim.solids} solids; payload truth ({tx:.2f}, {ty:.2f}, {tz:.2f}) m, "
                     f"{math.dist((tx, ty), (px, py)):.2f} m from the estimate")
    return "\n".join(lines)


def _load(verb: str, path: Path, resolve_sim: Callable[[Mission, Path], S | None]) -> tuple[Mission, S | None] | None:
    """The mission and its resolved `sim:` section, or None after printing the file error."""
    try:
        mission = load_mission(path)
        check_link(mission.link, path)  # the key file must be usable before anything flies
        return mission, resolve_sim(mission, path)
    except MissionFileError as exc:
        print(f"aerograsp {verb}: {exc}", file=sys.stderr)
        return None


def validate_main(mission_file: Path, resolve_sim: Callable[[Mission, Path], SimFacts | None]) -> ExitCode:
    """`aerograsp validate MISSION.yaml`: OK and a summary when valid, BAD_INPUT and the error otherwise."""
    loaded = _load("validate", mission_file, resolve_sim)
    if loaded is None:
        return ExitCode.BAD_INPUT
    mission, facts = loaded
    print(describe(mission, mission_file, facts))
    return ExitCode.OK


def run_main(options: RunOptions, resolve_sim: Callable[[Mission, Path], S | None],
             fly: Callable[[Mission, S | None, RunOptions], int]) -> int:
    """`aerograsp run MISSION.yaml [...]`: fly the mission; exit codes per DESIGN.md.

    `resolve_sim` validates the `sim:` section (None without one); `fly` gets its result and the
    options with the mission's `link:` section merged in (`apply_signing`).
    """
    loaded = _load("run", options.mission, resolve_sim)
    if loaded is None:
        return ExitCode.BAD_INPUT
    mission, sim = loaded
    if options.model is not None:  # an identified model for the MPC (issue 25)
        from gcs.mission.model_file import apply_model_file  # noqa: PLC0415

        try:
            mission = apply_model_file(mission, options.model)
        except MissionFileError as exc:
            print(f"aerograsp run: --model: {exc}", file=sys.stderr)
            return ExitCode.BAD_INPUT
    if options.embedded and sim is None:
        print(f"aerograsp run: {options.mission}: $.sim: the mission has no sim: section; give --connect URL "
              "to fly a real vehicle", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:  # before anything is opened: the key both the GCS link and the embedded simulator use
        options = apply_signing(options, mission.link, options.mission)
    except SigningKeyError as exc:
        print(f"aerograsp run: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    return fly(mission, sim, options)
