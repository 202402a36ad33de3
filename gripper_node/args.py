"""The `aerograsp gripper` options, with no import beyond argparse (so `aerograsp --help` stays fast)."""

from __future__ import annotations

import argparse

__all__ = ["BACKEND_HELP", "DEFAULT_COMPONENT_ID", "add_arguments"]

BACKEND_HELP = "serial:DEVICE[:BAUD] (the gripper's microcontroller, default 115200 baud) or virtual"
DEFAULT_COMPONENT_ID = 158  # mavlink_dialect.gripper_contract.COMPONENT_ID (a test holds them equal)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="the vehicle's MAVLink network (mavlink-router endpoint, autopilot port), e.g. udpout:127.0.0.1:14540")
    p.add_argument("--backend", required=True, metavar="SPEC", help=BACKEND_HELP)
    p.add_argument("--system-id", type=int, default=None, metavar="N",
                   help="the vehicle's system id (default: learnt from the autopilot's heartbeat)")
    p.add_argument("--component-id", type=int, default=DEFAULT_COMPONENT_ID, metavar="N",
                   help=f"this gripper's component id (default {DEFAULT_COMPONENT_ID}, MAV_COMP_ID_PERIPHERAL)")
    v = p.add_argument_group("virtual backend")
    v.add_argument("--payload", default=None, metavar="X,Y[,Z]",
                   help="virtual payload's bottom centre in the autopilot's local frame, ENU [m]")
    v.add_argument("--payload-size", default="0.06,0.08", metavar="D,H", help="diameter, height [m]")
    v.add_argument("--payload-mass", type=float, default=0.2, metavar="KG", help="payload mass [kg]")
    v.add_argument("--membrane-offset", type=float, default=0.109, metavar="M",
                   help="vehicle's position reference to the open membrane's lowest point [m]")
    v.add_argument("--xy-tolerance", type=float, default=0.10, metavar="M",
                   help="horizontal slack beyond the two radii for 'over the payload' (the estimate's error) [m]")
    v.add_argument("--force-noise", type=float, default=0.02, metavar="N", help="load-cell noise, 1 sigma [N]")
    v.add_argument("--seed", type=int, default=0, help="noise seed")
