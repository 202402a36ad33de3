"""`aerograsp scenario {1,2,3,force}`: the paper's numerical validations.

Scenarios 1-3 are the MPC's (Figs. 7-9, `scenarios.mpc`); `force` is the force
control's closed-loop response of Fig. 6 (`scenarios.force`). The command line (parsed by
`gcs.cli`) becomes a `ScenarioOptions` here, once; the scenarios read only that.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from scenarios.options import ScenarioOptions

__all__ = ["main", "options_from_args"]


def options_from_args(args: argparse.Namespace) -> ScenarioOptions:
    """The typed options of `gcs.cli`'s `scenario` parser (which, --summary, --plot, --solver)."""
    summary: Path | None = args.summary
    plot: Path | None = args.plot
    return ScenarioOptions(which=str(args.which), summary=summary, plot=plot, solver=args.solver)


def main(args: argparse.Namespace) -> int:
    """`aerograsp scenario`: the exit code of the scenario run."""
    opts = options_from_args(args)
    if opts.which == "force":
        from scenarios.force import main as force_main

        return force_main(opts)
    from scenarios.mpc import main as mpc_main

    return mpc_main(opts)
