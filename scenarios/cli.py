"""`aerograsp scenario {1,2,3,force}`: the paper's numerical validations.

Scenarios 1-3 are the MPC's (Figs. 7-9, `scenarios.mpc`); `force` is the force
control's closed-loop response of Fig. 6 (`scenarios.force`).
"""

from __future__ import annotations

import argparse


def main(args: argparse.Namespace) -> int:
    if args.which == "force":
        from scenarios.force import main as force_main

        return force_main(args)
    from scenarios.mpc import main as mpc_main

    return mpc_main(args)
