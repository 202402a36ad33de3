"""The options of one `aerograsp run`, typed and built once at the composition root.

`RunOptions.from_namespace` is the only place that reads the parsed command line; everything below
takes the typed object (no `argparse.Namespace`, no `getattr(args, ...)`). A mission's `link:` section
merges into it once (`gcs.mission.link_config.apply_signing`, through `replace`).
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path

__all__ = ["RunOptions"]


@dataclass(frozen=True)
class RunOptions:
    """`aerograsp run MISSION.yaml [options]` (DESIGN.md's CLI contract)."""

    mission: Path
    connect: str | None = None          # None: fly the embedded simulator
    speed: float | None = None          # pace the simulator at X times real time
    lockstep: bool = False              # deterministic lockstep (default for the embedded simulator)
    log_dir: Path | None = None         # default runs/<timestamp>-<mission>/
    summary: Path | None = None         # also write the summary JSON here
    seed: int = 0                       # simulator random seed
    no_plots: bool = False
    signing_key: Path | None = None     # MAVLink 2 signing key file
    require_signing: bool = False       # refuse unsigned traffic
    target_system: int | None = None    # fly this MAVLink system (default: the first autopilot heard)
    system_id: int | None = None        # our MAVLink ids (default 245/190, gcs.link.identity; onboard 191)
    component_id: int | None = None
    onboard: bool = False               # speak as the vehicle's companion computer
    forward: str | None = None          # relay the vehicle link to a second ground station (gcs.link.forward)
    camera: str | None = None           # sim | none | realsense[:SERIAL] | replay:DIR (default: the mission's)
    record_camera: bool = False
    view: str | None = None             # None: no live view; "": 127.0.0.1:8765; else HOST:PORT
    autopilot: str | None = None        # a gcs.autopilot.PROFILES name (default: the mission's vehicle.autopilot)
    model: Path | None = None           # an identified MPC model file (`aerograsp identify --output`; issue 25)
    no_grasp: bool = False              # dry run: the whole route, no gripper required or commanded (issue 22)

    @property
    def embedded(self) -> bool:
        """No `--connect`: the composition root starts the bundled simulator."""
        return self.connect is None

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> RunOptions:
        """The parsed `run` subcommand as options (the composition root's one reading of argparse)."""
        values = vars(ns)
        return cls(**{f.name: values[f.name] for f in dataclasses.fields(cls) if f.name in values})

    def replace(self, **changes: object) -> RunOptions:
        """A copy with `changes` (field names); the options themselves never change."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]
