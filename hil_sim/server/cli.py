"""``aerograsp sim [MISSION.yaml] [--listen URL] [--speed X | --lockstep] [--serial-pty]``: the simulator standalone.

``main(args, config=None)`` takes the parsed namespace (from the composition root ``gcs.composition``
or :func:`build_parser` for ``python -m hil_sim``) and turns it into :class:`SimOptions` once, at the
top; everything below reads the typed options. ``config`` is the world when the caller resolved it
(``aerograsp sim MISSION.yaml``: the mission checked as a whole, the same world ``aerograsp run``
builds); without it the simulator reads the file's ``sim:`` section itself (:func:`load_sim_config`).
It prints where it listens, then serves until interrupted.
Exit codes: 0 after Ctrl-C / SIGTERM, 2 bad input (mission file, URL, signing key), 3 a port cannot be opened.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from aerocommon.constants import ExitCode
from aerocommon.safe_yaml import check_values, load_yaml_file
from hil_sim.config.sim import SimConfig
from mavlink_dialect import gripper_contract as contract

__all__ = ["SimOptions", "build_parser", "load_sim_config", "main"]

EXIT_OK, EXIT_BAD_INPUT, EXIT_LINK = int(ExitCode.OK), int(ExitCode.BAD_INPUT), int(ExitCode.LINK)
DEFAULT_CAMERA_PORT = 5601


@dataclass(frozen=True)
class SimOptions:
    """The options of one standalone simulator (``aerograsp sim`` / ``python -m hil_sim``)."""

    mission: Path | None = None           # the world's mission file (None: an empty world)
    listen: tuple[str, ...] = ()          # link URLs replacing PX4 SITL's default UDP pair
    speed: float = 1.0                    # X times real time (math.inf: unthrottled)
    lockstep: bool = False                # advance only on UG_SIM_LOCKSTEP grants
    serial_pty: bool = False              # also expose MAVLink on a pseudo-terminal
    camera_port: int | None = DEFAULT_CAMERA_PORT  # camera stream TCP port (0: any free one)
    seed: int = 0                         # noise and fault seed
    signing_key: Path | None = None       # MAVLink 2 signing key file
    require_signing: bool = False         # refuse unsigned traffic on every link
    gripper: str | None = None            # who speaks for the gripper (None: the mission's sim.gripper_served_by)

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> SimOptions:
        """The parsed command line as options: the one reading of argparse (absent values keep their defaults;
        ``aerograsp sim`` has no --camera-port, ``python -m hil_sim`` has)."""
        given = vars(ns)
        mission, listen, key = given.get("mission"), given.get("listen") or (), given.get("signing_key")
        camera_port = given.get("camera_port", DEFAULT_CAMERA_PORT)
        return cls(
            mission=None if mission is None else Path(mission),
            listen=(listen,) if isinstance(listen, str) else tuple(listen),
            speed=float(given.get("speed") or 1.0),
            lockstep=bool(given.get("lockstep", False)),
            serial_pty=bool(given.get("serial_pty", False)),
            camera_port=None if camera_port is None else int(camera_port),
            seed=int(given.get("seed") or 0),
            signing_key=None if key is None else Path(key),
            require_signing=bool(given.get("require_signing", False)),
            gripper="none" if given.get("stock") else given.get("gripper"),
        )


def load_sim_config(mission: Path | None) -> SimConfig:
    """The ``sim:`` section of a mission file as a SimConfig (a default world without a file).

    The simulator renders with the file's top-level ``camera:`` unless ``sim.camera`` is given (as
    ``aerograsp run`` does); the rest of the mission is the GCS's business and is not checked here.

    Raises:
        ValueError: the file is unreadable or its ``sim:`` section invalid (message names file, field, rule).
    """
    if mission is None:
        return SimConfig()
    # the same hostile-input limits as the GCS (size, UTF-8, depth, aliases, duplicate keys, non-finite)
    data = load_yaml_file(Path(mission))  # YamlInputError is a ValueError naming file, path, rule, value
    check_values(data, mission)
    if not isinstance(data, dict):
        raise ValueError(f"{mission}: $: top level must be a mapping (got {type(data).__name__})")
    sim = data.get("sim") or {}
    if not isinstance(sim, dict):
        raise ValueError(f"{mission}: $.sim: must be a mapping (got {type(sim).__name__})")
    sim = dict(sim)
    if "camera" not in sim and data.get("camera") is not None:
        sim["camera"] = data["camera"]
    try:
        return SimConfig.model_validate(sim)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"])
        raise ValueError(f"{mission}: $.sim{where}: {err['msg']} (got {err.get('input')!r})") from None


async def _serve(opts: SimOptions, config: SimConfig) -> int:
    from hil_sim.server.server import SimServer
    from hil_sim.server.signing import signing_from_options
    from mavlink_dialect.codec import SigningKeyError

    try:
        signing = signing_from_options(opts.signing_key, opts.require_signing)
    except SigningKeyError as exc:
        print(f"aerograsp sim: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if opts.gripper is not None:
        config = config.model_copy(update={"gripper_served_by": opts.gripper})
    server = SimServer(config, listen=opts.listen, speed=opts.speed, lockstep=opts.lockstep,
                       serial_pty=opts.serial_pty, camera_port=opts.camera_port, seed=opts.seed, signing=signing)
    try:
        await server.start()
    except (OSError, ValueError) as exc:
        print(f"aerograsp sim: cannot open the simulator's links: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT if isinstance(exc, ValueError) and not isinstance(exc, OSError) else EXIT_LINK
    clock = "lockstep (waiting for UG_SIM_LOCKSTEP grants)" if server.clock.lockstep else f"real time x {opts.speed:g}"
    grip = {"component": f"gripper as component {contract.COMPONENT_ID}", "autopilot": "gripper served by the autopilot",
            "none": "stock: no gripper, no dialect"}[config.gripper_served_by]
    print(f"aerograsp sim: MAVLink system 1 (PX4 emulation), {grip}, clock {clock}", flush=True)
    for addr in server.addresses:
        print(f"  {addr}", flush=True)
    if server.pty_device:
        print(f"  connect a serial client to {server.pty_device}", flush=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        # no signal handlers on Windows' event loop (NotImplementedError) or off the main thread (RuntimeError): Ctrl-C then ends the process without the clean stop
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await server.aclose()
    return EXIT_OK


def main(args: argparse.Namespace | SimOptions, config: SimConfig | None = None) -> int:
    """Run the simulator standalone until interrupted; return the exit code.

    `args`: the parsed command line (converted to :class:`SimOptions` here) or the options.
    `config`: the world, if the caller resolved it; otherwise read from the options' mission file.
    """
    opts = args if isinstance(args, SimOptions) else SimOptions.from_namespace(args)
    if config is None:
        try:
            config = load_sim_config(opts.mission)
        except ValueError as exc:
            print(f"aerograsp sim: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        return asyncio.run(_serve(opts, config))
    except KeyboardInterrupt:
        return EXIT_OK


_DESCRIPTION = """\
The bundled simulator on its own: a pybullet hexacopter with the universal jamming gripper, load cell
and RGB-D camera behind a PX4-like autopilot that speaks PX4's MAVLink on PX4 SITL's ports, so MAVSDK,
pymavlink/MAVProxy, QGroundControl and aerograsp connect to it as to PX4 SITL (docs/simulator.md).
Serves until Ctrl-C. The same as `aerograsp sim`, plus --camera-port."""

_EPILOG = """\
exit codes:
  0  stopped with Ctrl-C
  2  bad input: usage, a mission file (the message names file, field and value), a signing key
  3  a port or link could not be opened

example:
  python -m hil_sim missions/parking_garage.yaml --listen udpin:127.0.0.1:14560 --camera-port 0"""


def build_parser() -> argparse.ArgumentParser:
    """The same options as ``aerograsp sim`` (plus --camera-port), for ``python -m hil_sim``."""
    p = argparse.ArgumentParser(prog="python -m hil_sim", description=_DESCRIPTION, epilog=_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission", type=Path, nargs="?", metavar="MISSION.yaml",
                   help="mission file whose sim: section builds the world (default: an empty world)")
    p.add_argument("--listen", metavar="URL", action="append",
                   help="link URL (repeatable; default: PX4 SITL's UDP 14580 -> 14540 and 18570 -> 14550)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--speed", type=float, metavar="X", help="X times real time (default 1; inf = unthrottled)")
    clock.add_argument("--lockstep", action="store_true", help="advance only on UG_SIM_LOCKSTEP grants")
    p.add_argument("--serial-pty", action="store_true", help="also expose MAVLink on a pseudo-terminal")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--camera-port", type=int, default=5601, help="camera stream TCP port (default 5601; 0 = any)")
    p.add_argument("--signing-key", type=Path, metavar="FILE", help="MAVLink 2 signing key (32 bytes, chmod 600)")
    p.add_argument("--require-signing", action="store_true", help="require signed traffic on every link")
    add_gripper_options(p)
    return p


def add_gripper_options(p: argparse.ArgumentParser) -> None:
    """`--stock` / `--gripper`: who speaks for the simulated gripper (SimConfig.gripper_served_by)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--stock", action="store_true",
                   help="a stock PX4 (stands in for PX4 SITL): no gripper component, no dialect; pair with "
                        "`aerograsp gripper --backend virtual`")
    g.add_argument("--gripper", choices=["component", "autopilot", "none"], default=None,
                   help="the gripper as its own MAVLink component (default), served by the autopilot (the old "
                        "topology), or none")
