"""`aerograsp identify --connect URL [--yes-it-flies] [--axes x,y,z,yaw] [--output FILE.yaml] [--autopilot NAME]`.

`main(args)` builds `IdentifyOptions` from the parsed command line once; `identify(options)` flies the
steps (`gcs.sysid.fly`: confirmation, `run`'s preflight, the yield watch), prints Table 1's columns
(`format_table`) and the mission-usable YAML snippet (`to_yaml_snippet`, to stdout or `--output`);
progress goes to stderr (`gcs.sysid.progress`). Exit codes (`aerocommon.constants.ExitCode`, as `run`'s):
OK identified and landed; FAILED a response could not be fitted, preflight refused (nothing armed), the
vehicle refused a command, a takeover or failsafe (nothing sent after it), Ctrl-C; BAD_INPUT bad usage,
key file or autopilot, or no `--yes-it-flies` for a vehicle that is not the bundled simulator (before
anything flies); LINK link failure or loss (nothing sent after it).
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from aerocommon.constants import ExitCode
from gcs.sysid.fit import AXES, AxisFit, IdentificationError, table1

__all__ = ["IdentifyOptions", "format_table", "identify", "main", "to_yaml_snippet"]


@dataclass(frozen=True)
class IdentifyOptions:
    """The typed `identify` command line."""

    connect: str
    axes: tuple[str, ...] = AXES  # a non-empty subset of AXES, in the order flown
    output: Path | None = None  # write the YAML snippet here instead of stdout
    signing_key: Path | None = None
    require_signing: bool = False
    autopilot: str = "px4"  # a gcs.autopilot.PROFILES name
    yes_it_flies: bool = False  # the operator confirmed that it flies (needed unless the bundled simulator)

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> IdentifyOptions:
        """The parsed `identify` subcommand (`ValueError` naming the rule for bad --axes)."""
        axes = tuple(a.strip() for a in str(ns.axes or ",".join(AXES)).split(",") if a.strip())
        bad = [a for a in axes if a not in AXES]
        if bad or not axes:
            msg = f"--axes must be a non-empty subset of {','.join(AXES)} (got {','.join(bad)})"
            raise ValueError(msg)
        return cls(connect=str(ns.connect), axes=axes, output=ns.output, signing_key=ns.signing_key,
                   require_signing=bool(ns.require_signing), autopilot=str(ns.autopilot),
                   yes_it_flies=bool(getattr(ns, "yes_it_flies", False)))


def format_table(fits: Sequence[AxisFit]) -> str:
    """Table-1-style text: direction, k_i, tau_i, plus dead time and residual."""
    lines = ["direction  k_i    tau_i (s)  dead time (s)  rms residual  | (7) no dead time: tau_i (s)  rms"
             "  | Table 1: tau_i (s)  rms", "-" * 110]
    for f in fits:
        _, tau1 = table1(f.axis)
        lines.append(f"{f.axis:<10} {f.k:5.2f}  {f.tau_s:9.3f}  {f.dead_time_s:13.3f}  {f.rms_residual:12.4f}  | "
                     f"{f.tau_no_dead_s:26.3f}  {f.rms_no_dead:.4f}  | {tau1:16.2f}  {f.rms_table1:.4f}")
    worst = max(fits, key=lambda f: f.rms_table1 / max(f.rms_residual, 1e-9), default=None)
    if worst is not None:
        k1, tau1 = table1(worst.axis)
        lines.append(f"Table 1 vs this vehicle: worst axis {worst.axis}: tau {tau1:.2f} s vs {worst.tau_s:.2f} s + "
                     f"{worst.dead_time_s:.2f} s dead time, k {k1:.2f} vs {worst.k:.2f}; residual "
                     f"{worst.rms_table1 / max(worst.rms_residual, 1e-9):.1f}x the identified model's")
    return "\n".join(lines)


def to_yaml_snippet(fits: Sequence[AxisFit]) -> str:
    """A mission-usable YAML snippet (``mpc.model``); axes not identified keep Table 1's values."""
    from gcs.mpc.config import ModelGains

    base = ModelGains()
    k, tau = list(base.k), list(base.tau_s)
    for f in fits:
        i = AXES.index(f.axis)
        k[i], tau[i] = round(f.k, 4), round(f.tau_s, 4)
    axes = ", ".join(f.axis for f in fits)
    dead = ", ".join(f"{f.axis} {f.dead_time_s:.3f}" for f in fits)
    return (f"# identified by aerograsp identify, eq. (7); axes: {axes}; dead time [s] (not in the model): {dead}\n"
            "# fly with it: aerograsp run MISSION.yaml --model THIS_FILE\n"
            f"mpc:\n  model:\n    k: [{', '.join(map(str, k))}]\n    tau_s: [{', '.join(map(str, tau))}]\n")


def identify(options: IdentifyOptions) -> ExitCode:
    """Confirm, preflight, fly, fit, print; the exit code."""
    from gcs.autopilot import profile_named
    from gcs.sysid.fly import identify_vehicle  # the IO edge, only when flying
    from gcs.sysid.progress import Progress

    try:
        profile = profile_named(options.autopilot)
    except ValueError as exc:
        print(f"identify: --autopilot: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        with Progress() as progress:
            fits = asyncio.run(identify_vehicle(options.connect, options.axes, signing_key=options.signing_key,
                                                require_signing=options.require_signing, profile=profile,
                                                yes_it_flies=options.yes_it_flies, progress=progress))
    except Exception as exc:  # noqa: BLE001 - each failure has its exit code (`_failure`)
        code, text = _failure(exc, options.connect)
        print(f"identify: {text}", file=sys.stderr)
        return code
    except KeyboardInterrupt:
        print("identify: interrupted (Ctrl-C); the vehicle was landed if it was flying", file=sys.stderr)
        return ExitCode.FAILED
    print(format_table(fits))
    snippet = to_yaml_snippet(fits)
    if options.output is not None:
        options.output.write_text(snippet)
    else:
        print(snippet, end="")
    return ExitCode.OK


def _failure(exc: Exception, url: str) -> tuple[ExitCode, str]:
    """The exit code and message of a failed identification (re-raises what is not one)."""
    from gcs.link import CommandRejected, LinkError
    from gcs.sysid.guard import FlightEnded
    from gcs.sysid.preflight import NotConfirmed, PreflightRefused
    from mavlink_dialect.codec import SigningKeyError

    match exc:
        case NotConfirmed() | SigningKeyError():
            return ExitCode.BAD_INPUT, str(exc)
        case PreflightRefused():
            return ExitCode.FAILED, f"{exc}; nothing was armed"
        case FlightEnded() if exc.link_lost:
            return ExitCode.LINK, (f"{exc}; the GCS sent nothing more: the autopilot's own failsafe flies the "
                                   "vehicle (COM_OBL_RC_ACT after COM_OF_LOSS_T, NAV_DLL_ACT)")
        case FlightEnded():
            return ExitCode.FAILED, (f"{exc}; no setpoint, mode, arm or LAND was sent after it: the vehicle is "
                                     "in the pilot's (or the autopilot's) hands")
        case IdentificationError():
            return ExitCode.FAILED, str(exc)
        case CommandRejected():
            return ExitCode.FAILED, f"the vehicle refused a command: {exc}"
        case LinkError() | OSError():
            return ExitCode.LINK, f"link failure on {url}: {exc}"
    raise exc


def main(args: argparse.Namespace) -> ExitCode:
    """The `aerograsp identify` handler (`gcs.cli.HANDLERS`): typed options, then `identify`."""
    try:
        options = IdentifyOptions.from_namespace(args)
    except ValueError as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    return identify(options)
