"""`python -m gripper_node ...`: the same as `aerograsp gripper ...`."""

import sys

from gripper_node.cli import cli

sys.exit(cli())
