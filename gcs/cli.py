"""`aerograsp` command line: argument parsing and exit codes only, no logic.

Part of the composition root (with `gcs.composition`): the one place that names both the GCS and
the simulator. Each subcommand names the module and function that implements it; the module is
imported only when the subcommand runs, so `aerograsp --help` stays fast and a part that is missing
says so instead of breaking the others. `run`, `validate` and `sim` go through `gcs.composition`,
which validates a mission's `sim:` section with the simulator's model and wires the embedded simulator.

Exit codes (DESIGN.md, `aerocommon.constants.ExitCode`): 0 mission succeeded; 1 mission failed or
aborted safely; 2 bad input (usage, mission file); 3 link failure. Each handler turns the parsed
Namespace into its typed options (`RunOptions`, `IdentifyOptions`, `ViewOptions`, ...) once.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol

from aerocommon.constants import CAMERA_SPEC_HELP, CAMERA_SPEC_PATTERN, ExitCode
from gcs import __version__

# subcommand -> (module, function). The function takes the parsed Namespace, builds its typed options
# from it and returns an exit code (an `aerocommon.constants.ExitCode`).
HANDLERS: dict[str, tuple[str, str]] = {
    "run": ("gcs.composition", "run_main"),
    "sim": ("gcs.composition", "sim_main"),
    "validate": ("gcs.composition", "validate_main"),
    "scenario": ("scenarios.cli", "main"),
    "identify": ("gcs.sysid.command", "main"),
    "plot": ("gcs.flightlog.plots", "main"),
    "replay": ("gcs.flight.perception_replay", "main"),
    "view": ("gcs.view.replay", "main"),
    "campaign": ("gcs.campaign.commands", "campaign_main"),
}


class Subparsers(Protocol):
    """What the parser builders use of `ArgumentParser.add_subparsers()`."""

    def add_parser(self, name: str, *, help: str) -> argparse.ArgumentParser: ...


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        msg = f"must be a number (got {text!r})"
        raise argparse.ArgumentTypeError(msg) from None
    if not value > 0:
        msg = f"must be > 0 (got {value})"
        raise argparse.ArgumentTypeError(msg)
    return value


def _camera_spec(text: str) -> str:
    if re.fullmatch(CAMERA_SPEC_PATTERN, text) is None:  # fullmatch: no trailing newline either
        msg = f"must be {CAMERA_SPEC_HELP} (got {text!r})"
        raise argparse.ArgumentTypeError(msg)
    return text


def _add_clock_options(p: argparse.ArgumentParser) -> None:
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--speed", type=_positive_float, metavar="X",
                       help="pace the simulator at X times real time")
    clock.add_argument("--lockstep", action="store_true",
                       help="advance the simulator only as fast as the GCS keeps up (deterministic)")


def _add_signing_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="MAVLink 2 signing key file (32 raw bytes or 64 hex chars, chmod 600); docs/signing.md")
    p.add_argument("--require-signing", action="store_true",
                   help="refuse unsigned MAVLink traffic (needs --signing-key)")


def _add_run(sub: Subparsers) -> None:
    run = sub.add_parser("run", help="fly a mission (embedded simulator unless --connect)")
    run.add_argument("mission", type=Path, metavar="MISSION.yaml")
    run.add_argument("--connect", metavar="URL",
                     help="fly a real vehicle or PX4 SITL, e.g. udpin:0.0.0.0:14540, serial:///dev/ttyACM0:921600")
    _add_clock_options(run)
    run.add_argument("--log-dir", type=Path, metavar="DIR", help="flight log directory (default runs/<timestamp>/)")
    run.add_argument("--summary", type=Path, metavar="FILE.json", help="also write the summary JSON here")
    run.add_argument("--seed", type=int, default=0, help="simulator random seed (default 0)")
    run.add_argument("--no-plots", action="store_true", help="do not draw plots after the flight")
    _add_signing_options(run)
    run.add_argument("--target-system", type=int, metavar="N",
                     help="fly MAVLink system N (default: the first HEARTBEAT with an autopilot type)")
    run.add_argument("--autopilot", metavar="NAME",
                     help="autopilot profile, e.g. px4 (default: the mission's vehicle.autopilot)")
    run.add_argument("--camera", type=_camera_spec, metavar="SOURCE",
                     help=f"{CAMERA_SPEC_HELP} (default: the mission's camera.source, sim)")
    run.add_argument("--record-camera", action="store_true", help="record the frames the run used into LOG_DIR/camera/")
    run.add_argument("--view", nargs="?", const="", metavar="HOST:PORT",
                     help="serve the live view (default 127.0.0.1:8765); prints the URL and the control token")


def _add_sim(sub: Subparsers) -> None:
    sim = sub.add_parser("sim", help="run the bundled HIL simulator standalone")
    sim.add_argument("mission", type=Path, nargs="?", metavar="MISSION.yaml")
    sim.add_argument("--listen", metavar="URL", action="append",
                     help="where to speak MAVLink; repeat for more links (default: PX4 SITL's ports)")
    _add_clock_options(sim)
    sim.add_argument("--serial-pty", action="store_true", help="also expose MAVLink on a pseudo-terminal")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    _add_signing_options(sim)


def _add_tools(sub: Subparsers) -> None:
    """The commands besides flying and simulating: checks, the paper's scenarios, identification, logs."""
    val = sub.add_parser("validate", help="check a mission file and print a summary")
    val.add_argument("mission", type=Path, metavar="MISSION.yaml")

    scen = sub.add_parser("scenario", help="the paper's numerical validations (MPC 1-3, force control)")
    scen.add_argument("which", choices=["1", "2", "3", "force"])
    scen.add_argument("--summary", type=Path, metavar="FILE.json")
    scen.add_argument("--plot", type=Path, metavar="FILE.png")
    scen.add_argument("--solver", choices=["panoc", "ipopt"], default="panoc", help="MPC solver (default panoc)")

    ident = sub.add_parser("identify", help="velocity step responses -> k_i, tau_i of eq. (7) (Table 1)")
    ident.add_argument("--connect", metavar="URL", required=True)
    ident.add_argument("--output", type=Path, metavar="FILE.yaml", help="write a mission-usable YAML snippet")
    ident.add_argument("--axes", default="x,y,z,yaw", help="comma-separated axes (default x,y,z,yaw)")
    ident.add_argument("--autopilot", default="px4", metavar="NAME", help="autopilot profile (default px4)")
    _add_signing_options(ident)

    view = sub.add_parser("view", help="replay a finished flight on the live-view page")
    view.add_argument("log_dir", type=Path, metavar="LOG_DIR")
    view.add_argument("--speed", type=_positive_float, default=1.0, metavar="X", help="X times vehicle time (default 1)")
    view.add_argument("--listen", metavar="HOST:PORT", help="where to serve the page (default 127.0.0.1:8765)")

    plot = sub.add_parser("plot", help="redraw the plots of a flight log")
    plot.add_argument("log_dir", type=Path, metavar="LOG_DIR")

    rep = sub.add_parser("replay", help="re-run perception on a flight recorded with --record-camera")
    rep.add_argument("log_dir", type=Path, metavar="LOG_DIR")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aerograsp",
        description="Autonomous aerial pick-and-place with a universal jamming gripper "
                    "(MPC + sliding-mode force control over MAVLink).",
    )
    parser.add_argument("--version", action="version", version=f"aerograsp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_run(sub)
    _add_sim(sub)
    _add_tools(sub)

    from gcs.campaign.args import add_arguments as add_campaign_arguments  # argparse only: cheap

    add_campaign_arguments(sub.add_parser("campaign", help="many flights of a mission with varied fields "
                                                           "(local process pool or Ray): success rate, report"))
    return parser


def _resolve(command: str) -> Callable[[argparse.Namespace], int] | None:
    module_name, func_name = HANDLERS[command]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and (exc.name == module_name or module_name.startswith(exc.name + ".")):
            return None
        raise
    return getattr(module, func_name, None)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = _resolve(args.command)
    if handler is None:
        print(f"aerograsp {args.command}: not built yet in this version", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        return handler(args)
    except KeyboardInterrupt:
        print(f"aerograsp {args.command}: interrupted", file=sys.stderr)
        return ExitCode.FAILED


if __name__ == "__main__":
    sys.exit(main())
