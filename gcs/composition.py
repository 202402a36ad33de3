"""The composition root: the one gcs module besides `gcs/cli.py` that may import `hil_sim`.

It puts the GCS and the bundled simulator together, and nothing else does (tests/test_layers.py):

* `sim_config(mission, file)`: a mission's raw `sim:` section validated by the simulator's own model
  (`hil_sim.config.sim.SimConfig`; errors name `$.sim...` like the rest of the file), rendering with the
  mission's camera unless `sim.camera` is given, and its start checked against `home`.
* `EmbeddedSimulator` / `SimulationTruth`: `hil_sim.server.server.SimServer` behind the GCS's protocols
  (`gcs.flight.embedded.EmbeddedSim`, `TruthSource`), so `gcs.flight.app` flies it without importing it.
* The `aerograsp validate | run | sim` handlers: the GCS's command logic (`gcs.flight.commands`,
  `gcs.flight.app`) and the simulator's (`hil_sim.server.cli`) with the sim-specific parts plugged in.
  `run_main` turns the parsed command line into `gcs.flight.options.RunOptions` once and resolves the
  autopilot profile (`--autopilot`, else the mission's `vehicle.autopilot`) with `gcs.autopilot.profile_named`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ValidationError

from aerocommon.constants import ExitCode
from aerocommon.types import Vec3
from gcs.flight import commands
from gcs.flight.embedded import EmbeddedSim, EmbeddedSimFactory, TruthSource
from gcs.flight.options import RunOptions
from gcs.mission.errors import MissionFileError, from_validation_error
from gcs.mission.schema import Mission, load_mission
from hil_sim.config.sim import SimConfig
from hil_sim.server.signing import SimSigning, signing_from_options

if TYPE_CHECKING:  # the server pulls in pybullet (the `sim` extra); `run --connect` must not need it
    from hil_sim.server.server import SimServer

__all__ = [
    "EmbeddedSimulator", "SimulationTruth", "embedded_factory", "load_with_sim", "run_main", "sim_config", "sim_facts",
    "sim_main", "sim_signing", "validate_main",
]

_START_TOLERANCE_M = 0.05


def sim_config(m: Mission, file: Path | str = "<string>") -> SimConfig | None:
    """The simulator's world for a mission (None without `sim:`); it renders with the mission's
    camera unless `sim.camera` is given.

    Raises:
        MissionFileError: the section breaks the simulator's model or starts the vehicle off `home`.
    """
    if m.sim is None:
        return None
    data = dict(m.sim)
    data.setdefault("camera", m.camera.model_dump(exclude={"source", "required"}))  # the optics only
    try:
        cfg = SimConfig.model_validate(data)
    except ValidationError as exc:
        raise from_validation_error(file, exc, prefix=("sim",)) from None
    start = cfg.vehicle.start_position_m
    if max(abs(start[0] - m.home.position_m[0]), abs(start[1] - m.home.position_m[1])) > _START_TOLERANCE_M:
        rule = f"must match $.home.position_m {list(m.home.position_m)} in xy (the sim starts the vehicle there)"
        raise MissionFileError(file, "$.sim.vehicle.start_position_m", rule, list(start))
    return cfg


def load_with_sim(path: Path | str) -> tuple[Mission, SimConfig | None]:
    """Load a mission file and its simulator world (`MissionFileError` for either)."""
    mission = load_mission(path)
    return mission, sim_config(mission, path)


def sim_facts(cfg: SimConfig | None) -> commands.SimFacts | None:
    """What `aerograsp validate` prints about the simulated world."""
    if cfg is None:
        return None
    return commands.SimFacts(solids=len(cfg.world.obstacles), payload_truth_m=cfg.payload.position_m)


# ------------------------------------------------------------------------ the embedded simulator

class SimulationTruth:
    """`gcs.flight.embedded.TruthSource` over a running `hil_sim` server (config + live simulation)."""

    def __init__(self, server: SimServer) -> None:
        self._server = server
        self._payload = server.config.payload

    @property
    def payload_enabled(self) -> bool:
        return bool(self._payload.enabled)

    @property
    def payload_placed_m(self) -> Vec3:
        return self._payload.position_m

    @property
    def payload_height_m(self) -> float:
        return float(self._payload.height_m)

    def payload_position_m(self) -> Vec3:
        (x, y, z), _ = self._server.simulation.payload_pose()
        return (float(x), float(y), float(z))

    def touching_free_payload(self) -> bool:
        sim = self._server.simulation
        return bool(sim.penetration_m > 0.0 and not sim.payload_attached)

    def vertical_speed_m_s(self) -> float:
        return abs(float(self._server.simulation.truth().velocity_m_s[2]))

    def vehicle_position_m(self) -> Vec3:
        x, y, z = self._server.simulation.truth().position_m
        return (float(x), float(y), float(z))

    @property
    def collisions(self) -> int:
        return int(self._server.simulation.collisions)

    @property
    def min_clearance_m(self) -> float:
        return float(self._server.simulation.min_clearance_m)


class EmbeddedSimulator:
    """`gcs.flight.embedded.EmbeddedSim`: the bundled simulator in-process, camera stream on an ephemeral port."""

    def __init__(self, config: SimConfig, *, send_to: str, lockstep: bool, speed: float, seed: int,
                 signing: SimSigning | None = None) -> None:
        from hil_sim.server.server import SimServer  # only when the embedded simulator flies

        self._server = SimServer(config, listen=[send_to], lockstep=lockstep, speed=speed, camera_port=0, seed=seed,
                                 signing=signing)
        self._truth = SimulationTruth(self._server)

    @property
    def server(self) -> SimServer:
        """The simulator itself (its signing counters and autopilot, for tests)."""
        return self._server

    async def start(self) -> None:
        await self._server.start()

    async def aclose(self) -> None:
        await self._server.aclose()

    @property
    def camera_port(self) -> int | None:
        camera = self._server.camera
        return None if camera is None else int(camera.port)

    @property
    def truth(self) -> TruthSource | None:
        return self._truth if self._server.sim is not None else None

    def companion_ns(self) -> int:
        sim = self._server.sim
        return self._server.companion.ns(float(sim.t_s) if sim is not None else 0.0)


def embedded_factory(config: SimConfig, signing: SimSigning | None = None) -> EmbeddedSimFactory:
    """`gcs.flight.embedded.EmbeddedSimFactory` for one world: what `gcs.flight.app.fly` starts without --connect.

    `signing`: the simulator's MAV_SIGN_CFG-like policy (the run's merged signing options, so with
    --signing-key or the mission's `link:` the embedded flight is signed end to end).
    """

    def build(*, send_to: str, lockstep: bool, speed: float, seed: int) -> EmbeddedSim:
        return EmbeddedSimulator(config, send_to=send_to, lockstep=lockstep, speed=speed, seed=seed, signing=signing)

    return build


# ------------------------------------------------------------------------------ command handlers

def validate_main(args: argparse.Namespace) -> int:
    """`aerograsp validate MISSION.yaml` (the mission and its `sim:` section)."""
    return commands.validate_main(Path(args.mission), lambda m, path: sim_facts(sim_config(m, path)))


def sim_signing(options: RunOptions) -> SimSigning:
    """The embedded simulator's signing policy from the run's merged options (`SigningKeyError` for a bad key)."""
    return signing_from_options(options.signing_key, options.require_signing)


def _fly(mission: Mission, sim: SimConfig | None, options: RunOptions) -> int:
    from gcs.autopilot import profile_named
    from gcs.flight.app import run_mission  # heavy imports only when flying

    given, name = ("--autopilot", options.autopilot) if options.autopilot is not None else (
        f"{options.mission}: $.vehicle.autopilot", mission.vehicle.autopilot)
    try:
        profile = profile_named(name)
    except ValueError as exc:
        print(f"aerograsp run: {given}: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    # options.signing_key/require_signing are already merged with the mission's link: and checked
    embedded = embedded_factory(sim, sim_signing(options)) if sim is not None and options.embedded else None
    solids = None
    if embedded is not None and options.view is not None:  # the live view's map (display only)
        from gcs.view.scene import solids_from_sim_section

        solids = solids_from_sim_section(mission.sim)
    return run_mission(mission, options, embedded=embedded, profile=profile, view_solids=solids)


def run_main(args: argparse.Namespace) -> int:
    """`aerograsp run MISSION.yaml [...]`: the embedded simulator unless --connect.

    The parsed command line becomes `RunOptions` here, once; everything below takes the typed options.
    """
    return commands.run_main(RunOptions.from_namespace(args), sim_config, _fly)


def sim_main(args: argparse.Namespace) -> int:
    """`aerograsp sim [MISSION.yaml]`: the simulator standalone on the world `aerograsp run` would build."""
    from hil_sim.server.cli import main

    if args.mission is None:
        return main(args)
    try:
        _, cfg = load_with_sim(args.mission)
    except MissionFileError as exc:
        print(f"aerograsp sim: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    return main(args, config=cfg if cfg is not None else SimConfig())


def schema_main(args: argparse.Namespace) -> int:
    """`aerograsp schema [--out FILE]`: the mission JSON Schema, its `sim:` section from the simulator's model."""
    from gcs.mission.json_schema import main

    return main(args, SimConfig.model_json_schema())
