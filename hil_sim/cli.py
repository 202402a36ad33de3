"""``aerograsp sim [MISSION.yaml] [--listen URL] [--speed X | --lockstep] [--serial-pty]``: the simulator standalone.

``main(args)`` takes the parsed namespace (from ``gcs.cli`` or :func:`build_parser` for
``python -m hil_sim``): ``mission: Path | None``, ``listen: str | list[str] | None``,
``speed: float | None``, ``lockstep: bool``, ``serial_pty: bool`` and optionally ``seed: int`` and
``camera_port: int``. It prints where it listens, then serves until interrupted.
Exit codes: 0 after Ctrl-C / SIGTERM, 2 bad input (mission file, URL), 3 a port cannot be opened.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from pathlib import Path
from typing import Any

__all__ = ["build_parser", "load_sim_config", "main"]

EXIT_OK, EXIT_BAD_INPUT, EXIT_LINK = 0, 2, 3


def load_sim_config(mission: Path | None) -> Any:
    """The ``sim:`` section of a mission file as a SimConfig (a default world without a file).

    Raises:
        ValueError: the file is unreadable or invalid (the message names file, field and rule).
    """
    from hil_sim.config import SimConfig

    if mission is None:
        return SimConfig()
    from gcs.mission.build import sim_config
    from gcs.mission.schema import load_mission

    # The same world (and the mission's camera) as `aerograsp run` builds for the embedded sim.
    sim = sim_config(load_mission(mission))
    return SimConfig() if sim is None else sim


async def _serve(args: argparse.Namespace, config: Any) -> int:
    from hil_sim.server import SimServer

    listen = getattr(args, "listen", None)
    speed = getattr(args, "speed", None) or 1.0
    server = SimServer(
        config,
        listen=listen,
        speed=speed,
        lockstep=bool(getattr(args, "lockstep", False)),
        serial_pty=bool(getattr(args, "serial_pty", False)),
        camera_port=getattr(args, "camera_port", 5601),
        seed=int(getattr(args, "seed", 0) or 0),
    )
    try:
        await server.start()
    except (OSError, ValueError) as exc:
        print(f"aerograsp sim: cannot open the simulator's links: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT if isinstance(exc, ValueError) and not isinstance(exc, OSError) else EXIT_LINK
    clock = "lockstep (waiting for UG_SIM_LOCKSTEP grants)" if server.clock.lockstep else f"real time x {speed:g}"
    print(f"aerograsp sim: MAVLink system 1 (PX4 emulation), clock {clock}", flush=True)
    for addr in server.addresses:
        print(f"  {addr}", flush=True)
    if server.pty_device:
        print(f"  connect a serial client to {server.pty_device}", flush=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await server.aclose()
    return EXIT_OK


def main(args: argparse.Namespace) -> int:
    """Run the simulator standalone until interrupted; return the exit code."""
    try:
        config = load_sim_config(getattr(args, "mission", None))
    except ValueError as exc:
        print(f"aerograsp sim: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return asyncio.run(_serve(args, config))
    except KeyboardInterrupt:
        return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The same options as ``aerograsp sim`` (plus --camera-port), for ``python -m hil_sim``."""
    p = argparse.ArgumentParser(prog="python -m hil_sim", description="the bundled PX4-like HIL simulator")
    p.add_argument("mission", type=Path, nargs="?", metavar="MISSION.yaml")
    p.add_argument("--listen", metavar="URL", action="append",
                   help="link URL (repeatable; default: PX4 SITL's UDP 14580 -> 14540 and 18570 -> 14550)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--speed", type=float, metavar="X", help="X times real time (default 1; inf = unthrottled)")
    clock.add_argument("--lockstep", action="store_true", help="advance only on UG_SIM_LOCKSTEP grants")
    p.add_argument("--serial-pty", action="store_true", help="also expose MAVLink on a pseudo-terminal")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--camera-port", type=int, default=5601, help="camera stream TCP port (default 5601; 0 = any)")
    return p
