"""`python -m gcs.campaign MISSION.yaml --runs N ...`: the same as `aerograsp campaign`."""

from __future__ import annotations

import argparse
import sys

from gcs.campaign.args import add_arguments
from gcs.campaign.commands import campaign_main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="aerograsp campaign", description=campaign_main.__doc__)
    add_arguments(parser)
    sys.exit(campaign_main(parser.parse_args()))
