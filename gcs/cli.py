"""`aerograsp` command line: argument parsing and exit codes only, no logic.

Part of the composition root (with `gcs.composition`): the one place that names both the GCS and
the simulator (and the vehicle-side gripper node, `aerograsp gripper`). Each subcommand names the module and function that implements it; the module is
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
import importlib.util
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol, Unpack

from aerocommon.constants import CAMERA_SPEC_HELP, CAMERA_SPEC_PATTERN, ExitCode
from gcs import __version__
from gcs.cli_help import ParserHelp, parser_help, top_level_help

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
    "gripper": ("gripper_node.cli", "main"),
    "signing": ("gcs.link.provision", "main"),
    "examples": ("gcs.examples", "main"),
    "schema": ("gcs.composition", "schema_main"),
}


class Subparsers(Protocol):
    """What the parser builders use of `ArgumentParser.add_subparsers()`."""

    def add_parser(self, name: str, **kwargs: Unpack[ParserHelp]) -> argparse.ArgumentParser: ...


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


def _link_url(text: str) -> str:
    """A `--connect` URL, checked before anything opens (a bad form is usage: exit 2)."""
    from aerocommon.transport.url import parse_link_url  # no IO, cheap
    from gcs.link.errors import LinkUrlError

    try:
        parse_link_url(text)
    except LinkUrlError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _mavlink_id(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        msg = f"must be an integer 1..255 (got {text!r})"
        raise argparse.ArgumentTypeError(msg) from None
    if not 1 <= value <= 255:
        msg = f"must be 1..255 (got {value})"
        raise argparse.ArgumentTypeError(msg)
    return value


def _add_identity_options(p: argparse.ArgumentParser) -> None:
    """Who we are on the MAVLink network (gcs.link.identity; docs/operating.md "Identity")."""
    p.add_argument("--system-id", type=_mavlink_id, metavar="N",
                   help="our MAVLink system id (default 245, not QGroundControl's 255; --onboard: the vehicle's)")
    p.add_argument("--component-id", type=_mavlink_id, metavar="N", help="our component id (default 190; --onboard: 191)")
    p.add_argument("--onboard", action="store_true",
                   help="speak as the vehicle's companion computer (MAV_TYPE_ONBOARD_CONTROLLER, component 191)")
    p.add_argument("--forward", type=_link_url, metavar="URL",
                   help="relay the vehicle link both ways to a second ground station, e.g. udpout:192.168.1.20:14550")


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


def _add_gripper_parser(sub: Subparsers) -> None:
    from gripper_node.args import add_arguments  # argparse only: --help stays fast

    add_arguments(sub.add_parser("gripper", **parser_help("gripper")))


def _add_sim_gripper_options(p: argparse.ArgumentParser) -> None:
    # the same flags as hil_sim.server.cli.add_gripper_options (not imported: --help stays fast)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--stock", action="store_true", help="a stock PX4 (stands in for PX4 SITL): no gripper "
                   "component, no dialect; pair with `aerograsp gripper --backend virtual`")
    g.add_argument("--gripper", choices=["component", "autopilot", "none"], default=None,
                   help="the gripper as its own MAVLink component (default), served by the autopilot, or none")


def _add_run(sub: Subparsers) -> None:
    run = sub.add_parser("run", **parser_help("run"))
    run.add_argument("mission", type=Path, metavar="MISSION.yaml", help="the mission file to fly")
    run.add_argument("--connect", metavar="URL", type=_link_url,
                     help="fly a real vehicle or PX4 SITL, e.g. udpin:0.0.0.0:14540, serial:///dev/ttyACM0:921600")
    _add_clock_options(run)
    run.add_argument("--log-dir", type=Path, metavar="DIR", help="flight log directory (default runs/<timestamp>/)")
    run.add_argument("--summary", type=Path, metavar="FILE.json", help="also write the summary JSON here")
    run.add_argument("--seed", type=int, default=0, help="simulator random seed (default 0)")
    run.add_argument("--no-plots", action="store_true", help="do not draw plots after the flight")
    _add_signing_options(run)
    _add_identity_options(run)
    run.add_argument("--target-system", type=int, metavar="N",
                     help="fly MAVLink system N (default: the first HEARTBEAT with an autopilot type)")
    run.add_argument("--autopilot", metavar="NAME",
                     help="autopilot profile, e.g. px4 (default: the mission's vehicle.autopilot)")
    run.add_argument("--camera", type=_camera_spec, metavar="SOURCE",
                     help=f"{CAMERA_SPEC_HELP} (default: the mission's camera.source, sim)")
    run.add_argument("--record-camera", action="store_true", help="record the frames the run used into LOG_DIR/camera/")
    run.add_argument("--model", type=Path, metavar="FILE.yaml",
                     help="fly the MPC with this identified model (`aerograsp identify --output`), not Table 1's")
    run.add_argument("--no-grasp", action="store_true",
                     help="dry run for first flights: fly the whole route (take-off, approach and the look hover "
                     "beside the payload estimate, transit, hover over the drop-off, return, land) without a "
                     "gripper: none is required at preflight, no gripper command is ever sent")
    run.add_argument("--view", nargs="?", const="", metavar="HOST:PORT",
                     help="serve the live view (default 127.0.0.1:8765); prints the URL and the control token")


def _add_sim(sub: Subparsers) -> None:
    sim = sub.add_parser("sim", **parser_help("sim"))
    sim.add_argument("mission", type=Path, nargs="?", metavar="MISSION.yaml",
                     help="mission file whose sim: section builds the world (default: an empty world)")
    sim.add_argument("--listen", metavar="URL", action="append",
                     help="where to speak MAVLink; repeat for more links (default: PX4 SITL's ports)")
    _add_clock_options(sim)
    sim.add_argument("--serial-pty", action="store_true", help="also expose MAVLink on a pseudo-terminal")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    _add_sim_gripper_options(sim)
    _add_signing_options(sim)


def _add_tools(sub: Subparsers) -> None:
    """The commands besides flying and simulating: checks, the paper's scenarios, identification, logs."""
    val = sub.add_parser("validate", **parser_help("validate"))
    val.add_argument("mission", type=Path, metavar="MISSION.yaml", help="the mission file to check")

    scen = sub.add_parser("scenario", **parser_help("scenario"))
    scen.add_argument("which", choices=["1", "2", "3", "force"],
                      help="1, 2, 3: the MPC scenarios of Figs. 7-9; force: the force-control response of Fig. 6")
    scen.add_argument("--summary", type=Path, metavar="FILE.json", help="also write the metrics as JSON here")
    scen.add_argument("--plot", type=Path, metavar="FILE.png", help="draw the run (like the paper's figure) here")
    scen.add_argument("--solver", choices=["panoc", "ipopt"], default="panoc", help="MPC solver (default panoc)")

    ident = sub.add_parser("identify", **parser_help("identify"))
    ident.add_argument("--connect", metavar="URL", required=True, type=_link_url,
                       help="the vehicle or PX4 SITL, e.g. udpin:0.0.0.0:14540 (it flies: clear airspace, 2 m up)")
    ident.add_argument("--yes-it-flies", action="store_true",
                       help="confirm that identify may arm, take off and fly the vehicle (required on every link "
                            "but a loopback one to the bundled simulator)")
    ident.add_argument("--output", type=Path, metavar="FILE.yaml", help="write a mission-usable YAML snippet")
    ident.add_argument("--axes", default="x,y,z,yaw", help="comma-separated axes (default x,y,z,yaw)")
    ident.add_argument("--autopilot", default="px4", metavar="NAME", help="autopilot profile (default px4)")
    _add_signing_options(ident)

    view = sub.add_parser("view", **parser_help("view"))
    view.add_argument("log_dir", type=Path, metavar="LOG_DIR", help="a flight log directory (aerograsp run --log-dir)")
    view.add_argument("--speed", type=_positive_float, default=1.0, metavar="X", help="X times vehicle time (default 1)")
    view.add_argument("--listen", metavar="HOST:PORT", help="where to serve the page (default 127.0.0.1:8765)")

    plot = sub.add_parser("plot", **parser_help("plot"))
    plot.add_argument("log_dir", type=Path, metavar="LOG_DIR", help="a flight log directory (aerograsp run --log-dir)")

    rep = sub.add_parser("replay", **parser_help("replay"))
    rep.add_argument("log_dir", type=Path, metavar="LOG_DIR", help="a flight log recorded with --record-camera")

    ex = sub.add_parser("examples", **parser_help("examples"))
    ex.add_argument("--copy", type=Path, metavar="DIR", help="copy the shipped missions into DIR (created)")
    schema = sub.add_parser("schema", **parser_help("schema"))
    schema.add_argument("--out", type=Path, metavar="FILE", help="write the schema to FILE instead of stdout")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="aerograsp", **top_level_help())
    parser.add_argument("--version", action="version", version=f"aerograsp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_run(sub)
    _add_sim(sub)
    _add_tools(sub)
    _add_gripper_parser(sub)

    from gcs.campaign.args import add_arguments as add_campaign_arguments  # argparse only: cheap

    add_campaign_arguments(sub.add_parser("campaign", **parser_help("campaign")))
    _add_link_tools(sub)
    return parser


def _add_link_tools(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from gcs.link.provision import add_arguments as add_signing_arguments  # argparse only: cheap

    add_signing_arguments(sub.add_parser("signing", **parser_help("signing")))


def _resolve(command: str) -> Callable[[argparse.Namespace], int] | None:
    module_name, func_name = HANDLERS[command]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and (exc.name == module_name or module_name.startswith(exc.name + ".")):
            return None
        raise
    return getattr(module, func_name, None)


def _needs_simulator(args: argparse.Namespace) -> bool:
    """Commands that start the bundled simulator here (pybullet, the `sim` extra); Ray flies on its workers."""
    if args.command == "campaign":
        return bool(args.engine == "local")
    return args.command == "sim" or (args.command == "run" and not args.connect)


def _missing_simulator(args: argparse.Namespace) -> str | None:
    """Why the command cannot run without pybullet, or None when it can (or pybullet is there)."""
    if not _needs_simulator(args) or importlib.util.find_spec("pybullet") is not None:
        return None
    what = "flies on the bundled simulator without --connect" if args.command == "run" else "runs the bundled simulator"
    return f"this command {what}, which needs pybullet: pip install 'aerograsp[sim]' (or fly a vehicle with --connect URL)"


def _needs_mpc(args: argparse.Namespace) -> bool:
    """Commands that solve the MPC, whose first build compiles C (scenario `force` does not)."""
    return args.command in {"run", "campaign"} or (args.command == "scenario" and args.which != "force")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = _resolve(args.command)
    if handler is None:
        print(f"aerograsp {args.command}: not built yet in this version", file=sys.stderr)
        return ExitCode.BAD_INPUT
    missing = _missing_simulator(args)
    if missing is not None:
        print(f"aerograsp {args.command}: {missing}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        if _needs_mpc(args):  # up front: before a link is opened or a flight starts
            from gcs.mpc.toolchain import require_c_compiler

            require_c_compiler()
        return handler(args)
    except KeyboardInterrupt:
        print(f"aerograsp {args.command}: interrupted", file=sys.stderr)
        return ExitCode.FAILED
    except Exception as exc:
        from gcs.mpc.toolchain import CompilerMissingError  # loaded already whenever it can be raised

        if not isinstance(exc, CompilerMissingError):
            raise
        print(f"aerograsp {args.command}: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
