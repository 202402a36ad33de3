"""`aerograsp gripper` (also `python -m gripper_node`): arguments, backend choice and exit codes.

Exit codes as the rest of aerograsp: 0 stopped by a signal, 2 bad input (naming the option and value),
3 the MAVLink link or the microcontroller's port cannot be opened or closed under us.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from collections.abc import Sequence

from aerocommon.constants import ExitCode
from aerocommon.transport import LinkUrlError, TransportError, parse_link_url
from gripper_node.args import BACKEND_HELP, add_arguments
from gripper_node.node import NodeConfig
from gripper_node.runner import SerialBackend, VirtualBackend, run_node
from gripper_node.virtual import VirtualPayload

__all__ = ["add_arguments", "build_parser", "main", "parse_backend"]



class BadInput(ValueError):
    """An option's value is wrong; the message names the option and the value."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="aerograsp gripper", description="The vehicle-side jamming-gripper node.")
    add_arguments(p)
    return p


def _floats(option: str, text: str, n: tuple[int, ...]) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in n or not all(v == v and abs(v) < 1e6 for v in vals):
        want = " or ".join(str(k) for k in n)
        msg = f"{option}: needs {want} comma-separated numbers (got {text!r})"
        raise BadInput(msg)
    return vals


def parse_backend(args: argparse.Namespace) -> SerialBackend | VirtualBackend:
    spec: str = args.backend
    if spec == "virtual":
        if args.payload is None:
            msg = "--backend virtual: needs --payload X,Y[,Z] (where the virtual payload stands)"
            raise BadInput(msg)
        xyz = _floats("--payload", args.payload, (2, 3)) + [0.0]
        d, h = _floats("--payload-size", args.payload_size, (2,))
        if d <= 0 or h <= 0 or not args.payload_mass > 0:
            msg = f"--payload-size/--payload-mass: must be > 0 (got {args.payload_size!r}, {args.payload_mass})"
            raise BadInput(msg)
        payload = VirtualPayload(xyz[0], xyz[1], xyz[2], d, h, args.payload_mass)
        if not 0.0 <= args.xy_tolerance < 10.0:
            msg = f"--xy-tolerance: must be 0..10 m (got {args.xy_tolerance})"
            raise BadInput(msg)
        return VirtualBackend(payload, args.membrane_offset, args.force_noise, args.seed, args.xy_tolerance)
    if spec.startswith("serial:") and len(spec) > len("serial:"):
        device, sep, baud = spec[len("serial:"):].rpartition(":")
        if sep and baud.isdigit() and device:
            return SerialBackend(device, int(baud))
        if sep and device and not baud.isdigit():
            msg = f"--backend: baud rate must be a positive integer (got {spec!r})"
            raise BadInput(msg)
        return SerialBackend(spec[len("serial:"):])
    msg = f"--backend: must be {BACKEND_HELP} (got {spec!r})"
    raise BadInput(msg)


def _config(args: argparse.Namespace) -> NodeConfig:
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        msg = f"--system-id: must be 1..255 (got {args.system_id})"
        raise BadInput(msg)
    if not 1 <= args.component_id <= 255:
        msg = f"--component-id: must be 1..255 (got {args.component_id})"
        raise BadInput(msg)
    return NodeConfig(system_id=args.system_id, component_id=args.component_id)


async def _serve(args: argparse.Namespace, backend: SerialBackend | VirtualBackend, cfg: NodeConfig) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        # no signal handlers on Windows' event loop (NotImplementedError) or off the main thread (RuntimeError): Ctrl-C then ends the process without the clean stop
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    await run_node(args.connect, backend, cfg, stop)


def main(args: argparse.Namespace) -> int:
    """Run the node until SIGINT/SIGTERM."""
    try:
        parse_link_url(args.connect)
        backend = parse_backend(args)
        cfg = _config(args)
    except (BadInput, LinkUrlError) as exc:
        print(f"aerograsp gripper: {exc}", file=sys.stderr)
        return int(ExitCode.BAD_INPUT)
    try:
        asyncio.run(_serve(args, backend, cfg))
    except TransportError as exc:
        print(f"aerograsp gripper: {exc}", file=sys.stderr)
        return int(ExitCode.LINK)
    return int(ExitCode.OK)


def cli(argv: Sequence[str] | None = None) -> int:
    return main(build_parser().parse_args(argv))
