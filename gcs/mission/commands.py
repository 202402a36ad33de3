"""`aerograsp validate` and `aerograsp run` handlers (the CLI parses; these return exit codes)."""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

from gcs.mission.errors import MissionFileError
from gcs.mission.schema import Mission, load_mission

__all__ = ["describe", "run_main", "validate_main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_LINK = 0, 1, 2, 3


def describe(m: Mission, path: Path | str) -> str:
    """A readable multi-line summary of a valid mission."""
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
    if m.sim is None:
        lines.append("  sim         none (real vehicle only: use --connect)")
    else:
        n = len(m.sim.world.obstacles) if hasattr(m.sim, "world") else "?"
        tx, ty, tz = m.sim.payload.position_m if hasattr(m.sim, "payload") else (math.nan,) * 3
        lines.append(f"  sim         {n} solids; payload truth ({tx:.2f}, {ty:.2f}, {tz:.2f}) m, "
                     f"{math.dist((tx, ty), (px, py)):.2f} m from the estimate")
    return "\n".join(lines)


def validate_main(args: argparse.Namespace) -> int:
    """`aerograsp validate MISSION.yaml`: 0 and a summary when valid, 2 and the error otherwise."""
    try:
        mission = load_mission(args.mission)
    except MissionFileError as exc:
        print(f"aerograsp validate: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(describe(mission, args.mission))
    return EXIT_OK


def run_main(args: argparse.Namespace) -> int:
    """`aerograsp run MISSION.yaml [...]`: fly the mission; exit codes per DESIGN.md."""
    try:
        mission = load_mission(args.mission)
    except MissionFileError as exc:
        print(f"aerograsp run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if getattr(args, "connect", None) is None and mission.sim is None:
        print(f"aerograsp run: {args.mission}: $.sim: the mission has no sim: section; give --connect URL "
              "to fly a real vehicle", file=sys.stderr)
        return EXIT_BAD_INPUT
    from gcs.app import run_mission  # heavy imports only when flying

    return run_mission(mission, args)
