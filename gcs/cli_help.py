"""The help text of every `aerograsp` command: what it does, its exit codes and one example.

Kept apart from `gcs/cli.py` (which builds the parser) so the parser code stays short and the texts
read as one page. `parser_help(name)` gives the keyword arguments for `add_parser` (or
`ArgumentParser`): `description`, an `epilog` with an "exit codes" section and an example, and a
formatter that keeps their line breaks. tests/test_cli_help.py walks the parser and checks that every
subcommand has all three.
"""

from __future__ import annotations

import argparse
import textwrap
from dataclasses import dataclass
from typing import TypedDict

__all__ = ["COMMANDS", "CommandHelp", "ParserHelp", "TopLevelHelp", "parser_help", "top_level_help"]


@dataclass(frozen=True, slots=True)
class CommandHelp:
    """One command's help: a one-line summary (the parent's list), a description, exit codes, examples."""

    summary: str
    description: str
    exit_codes: tuple[tuple[int, str], ...]
    examples: tuple[str, ...]

    def epilog(self) -> str:
        codes = "\n".join(f"  {code}  {text}" for code, text in self.exit_codes)
        examples = "\n".join(f"  {line}" for line in self.examples)
        return f"exit codes:\n{codes}\n\nexample:\n{examples}"


_BAD = (2, "bad input: usage, a mission file (the message names file, field and value)")

COMMANDS: dict[str, CommandHelp] = {
    "aerograsp": CommandHelp(
        "", "Autonomous aerial pick-and-place with a universal jamming gripper: perception-, obstacle- and "
        "grasp-aware MPC (PANOC) and sliding-mode force control, flying PX4 over MAVLink 2, with a bundled "
        "simulator. `aerograsp COMMAND --help` says what each command does.",
        ((0, "success"), (1, "the mission (or check) failed, or was aborted safely"), _BAD, (3, "link failure")),
        ("aerograsp examples --copy missions && aerograsp run missions/parking_garage.yaml",)),
    "run": CommandHelp(
        "fly a mission (embedded simulator unless --connect)",
        "Fly a mission file. Without --connect the bundled simulator starts in-process on the file's sim: "
        "world (lockstep unless --speed; needs the [sim] extra); with --connect URL the same code flies PX4 "
        "SITL or a vehicle in real time (docs/operating.md). The flight log, summary and plots go to "
        "--log-dir (default runs/<timestamp>-<name>/). The MPC is compiled to C on first use: a C compiler "
        "is required.",
        ((0, "mission succeeded (payload delivered, vehicle landed; --no-grasp: the route flown to the landing)"),
         (1, "mission failed or aborted safely; the summary's abort_kind says why"),
         (2, "bad input: usage, mission file, signing key; no C compiler; no pybullet without --connect"),
         (3, "link failure (no vehicle, lost or saturated link)")),
        ("aerograsp run missions/parking_garage.yaml --summary s.json",
         "aerograsp run MISSION.yaml --connect udpin:0.0.0.0:14540   # PX4 SITL or a vehicle",
         "aerograsp run MISSION.yaml --connect udpin:0.0.0.0:14540 --no-grasp   # first flight: no gripper")),
    "sim": CommandHelp(
        "run the bundled HIL simulator standalone",
        "Run the bundled simulator (pybullet hexacopter, gripper, camera, a PX4-like autopilot) as a vehicle "
        "of its own, on PX4 SITL's ports unless --listen; any MAVLink client connects to it as to PX4 SITL "
        "(docs/simulator.md). Serves until Ctrl-C. Needs the [sim] extra.",
        ((0, "stopped with Ctrl-C"), _BAD, (3, "a port or link could not be opened")),
        ("aerograsp sim missions/parking_garage.yaml --listen udpin:127.0.0.1:14560",)),
    "validate": CommandHelp(
        "check a mission file and print a summary",
        "Check a mission file against the mission format and its geometry rules (and its sim: section "
        "against the simulator's model), and print what the mission will do. Nothing is flown.",
        ((0, "the file is a valid mission"), (2, "it is not: the message names file, field, rule and value")),
        ("aerograsp validate missions/parking_garage.yaml",)),
    "scenario": CommandHelp(
        "the paper's numerical validations (MPC 1-3, force control)",
        "Run one of the paper's numerical scenarios on the MPC alone (1: obstacle with the target in view, "
        "2: target behind the camera, 3: grasping approach through the funnel) or the force-control "
        "response of Fig. 6 (force), check it against the paper's statements and print the metrics.",
        ((0, "the scenario met its checks"), (1, "it did not (the summary says which)"), _BAD),
        ("aerograsp scenario 3 --summary s3.json --plot s3.png",)),
    "identify": CommandHelp(
        "FLIES the vehicle: velocity steps -> k_i, tau_i of eq. (7) (Table 1)",
        "This command FLIES THE VEHICLE. It arms, switches to external control (PX4 OFFBOARD), takes off to 2 m, "
        "flies a 0.5 m/s velocity step on each axis (about 2 m along x, y and z; a 0.5 rad/s turn in yaw), then "
        "lands; it fits the first-order model (7) per axis: gain k_i and time constant tau_i, as the paper's Table "
        "1; --output writes them as a mission snippet (mpc.model). It needs --yes-it-flies on every link except a "
        "loopback one to the bundled simulator (`aerograsp sim`, which says so in AUTOPILOT_VERSION). Before "
        "arming it runs `aerograsp run`'s vehicle preflight (failsafe parameters, estimator, battery, "
        "COM_OF_LOSS_T) and refuses on any problem. In flight it yields as `run` does: a mode change it did not "
        "command (the pilot, another ground station, a failsafe) or a lost link stops every setpoint and command "
        "at once (no LAND, no re-arm, no mode) and says who took over. Progress goes to stderr "
        "(docs/operating.md, \"Identifying the vehicle\").",
        ((0, "identified and landed"),
         (1, "a response could not be fitted (it lands), preflight refused (nothing armed), the vehicle refused a "
             "command, a pilot/ground-station takeover or a failsafe (nothing sent after it), Ctrl-C (it lands)"),
         (2, "bad input: usage, key file, autopilot; no --yes-it-flies for a vehicle that is not the bundled "
             "simulator (nothing flown)"),
         (3, "link failure, or the link lost in flight (nothing sent after it)")),
        ("aerograsp identify --connect udpin:0.0.0.0:14540 --yes-it-flies --output model.yaml",)),
    "view": CommandHelp(
        "replay a finished flight on the live-view page",
        "Serve the live-view page for a finished flight log and replay it (map, MPC horizon, force, camera, "
        "phases) at --speed times vehicle time.",
        ((0, "served until Ctrl-C"), (2, "LOG_DIR is not a flight log, or the address is bad")),
        ("aerograsp view runs/2026-12-23T10-00-00-parking_garage --speed 4",)),
    "plot": CommandHelp(
        "redraw the plots of a flight log",
        "Redraw a flight log's plots (path, velocities, force, position; cf. the paper's Figs. 10-13) from "
        "its signals.csv into the log directory, and print their paths.",
        ((0, "drawn"), (2, "LOG_DIR is missing, empty or not a flight log (the message says which)")),
        ("aerograsp plot runs/2026-12-23T10-00-00-parking_garage",)),
    "replay": CommandHelp(
        "re-run perception on a flight recorded with --record-camera",
        "Run blob detection and tracking again on the camera frames a flight recorded (run --record-camera) "
        "and compare with the detections it logged.",
        ((0, "replayed; detections match"), (1, "detections differ from the log"), (2, "not a recording")),
        ("aerograsp replay runs/2026-12-23T10-00-00-parking_garage",)),
    "campaign": CommandHelp(
        "many flights of a mission with varied fields (local process pool or Ray): success rate, report",
        "Fly a mission many times on the bundled simulator with fields drawn per run (--vary PATH=DIST), on "
        "a local pool of worker processes or a Ray cluster, and report the success rate and its spread "
        "(docs/campaigns.md). Needs the [sim] extra (and [cluster] for --engine ray).",
        ((0, "every requested run finished, whatever the flights' outcomes"), (1, "interrupted"), _BAD),
        ("aerograsp campaign missions/parking_garage.yaml --runs 20 --vary sim.wind.gust_std_m_s=uniform:0:2 "
         "--workers 2 --out camp/",)),
    "examples": CommandHelp(
        "list or copy the example missions shipped with aerograsp",
        "List the example missions that ship inside the installed package (the paper's parking garage and "
        "scenarios 1-3 as missions), or copy them to DIR to edit and fly. Existing files are not overwritten.",
        ((0, "listed or copied"), (2, "DIR cannot be written, or a file there already exists")),
        ("aerograsp examples --copy my-missions && aerograsp run my-missions/parking_garage.yaml",)),
    "schema": CommandHelp(
        "print the JSON Schema of the mission format (for editors)",
        "Print (or write to --out) the JSON Schema (draft 2020-12) of the mission file format, sim: section "
        "included, so editors complete and check mission files (e.g. VS Code's YAML extension with "
        "`# yaml-language-server: $schema=mission.schema.json`). Cross-field rules stay with `validate`.",
        ((0, "printed or written"), (2, "--out cannot be written")),
        ("aerograsp schema --out mission.schema.json",)),
    "gripper": CommandHelp(
        "the vehicle-side gripper node (a MAVLink component beside any autopilot); docs/hardware.md",
        "Run the jamming gripper as its own MAVLink component (HEARTBEAT MAV_TYPE_GRIPPER, component 158) on "
        "the vehicle's network: UG_GRIPPER_STATUS at 100 Hz, UG_GRIPPER_COMMAND and MAV_CMD_DO_GRIPPER "
        "acknowledged. The backend is a microcontroller on a serial port (pump, valve, load cell; "
        "firmware/ug_gripper) or `virtual` (the UG model (1)-(3) driven by the vehicle's own telemetry, for a "
        "stock PX4 SITL). Losing the GCS never opens a gripper that holds a payload.",
        ((0, "stopped (Ctrl-C)"), (2, "bad input: a URL, a backend or a serial device"), (3, "link failure")),
        ("aerograsp gripper --connect udpin:0.0.0.0:14030 --backend serial:/dev/ttyUSB0:115200",)),
    "signing": CommandHelp(
        "MAVLink 2 signing: provision a vehicle's key (docs/signing.md)",
        "Send SETUP_SIGNING to a vehicle over a trusted (USB) link and confirm it by the vehicle's signed "
        "heartbeat; the key comes from a 32-byte key file or a passphrase (SHA-256, as MAVProxy).",
        ((0, "the vehicle signs with the new key"), (1, "not confirmed"), (2, "bad input: a URL, a key file"),
         (3, "link failure")),
        ("aerograsp signing setup --connect serial:///dev/ttyACM0:115200 --key key.bin",)),
}


class TopLevelHelp(TypedDict):
    """The `ArgumentParser` keywords of the `aerograsp` parser itself."""

    description: str
    epilog: str
    formatter_class: type[argparse.RawDescriptionHelpFormatter]


class ParserHelp(TopLevelHelp, total=False):
    """The `add_parser` keywords of a subcommand (plus its one-line `help` in the parent's list)."""

    help: str


def _wrap(text: str) -> str:
    """The description wrapped at 100 columns (the raw formatter keeps line breaks, so we set them)."""
    return textwrap.fill(text, width=100)


def top_level_help() -> TopLevelHelp:
    """Keyword arguments for the `aerograsp` ArgumentParser."""
    h = COMMANDS["aerograsp"]
    return TopLevelHelp(description=_wrap(h.description), epilog=h.epilog(),
                        formatter_class=argparse.RawDescriptionHelpFormatter)


def parser_help(name: str) -> ParserHelp:
    """Keyword arguments for `add_parser(name, ...)`: help, description, epilog and the formatter."""
    h = COMMANDS[name]
    kwargs = ParserHelp(description=_wrap(h.description), epilog=h.epilog(),
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    if h.summary:
        kwargs["help"] = h.summary
    return kwargs
