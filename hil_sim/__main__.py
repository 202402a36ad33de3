"""``python -m hil_sim``: run the bundled simulator (same options as ``aerograsp sim``)."""

import sys

from hil_sim.server.cli import build_parser, main

if __name__ == "__main__":
    args = build_parser().parse_args()
    if args.speed is not None and not args.speed > 0:
        build_parser().error(f"--speed must be > 0 (got {args.speed})")
    sys.exit(main(args))
