"""`aerograsp signing setup --connect URL`: give a vehicle its MAVLink 2 signing key (SETUP_SIGNING).

A vehicle learns its key from SETUP_SIGNING over a link it trusts (PX4: USB; a vehicle with signing
off takes it on any link). The message carries no reply, so the key is confirmed the only way the wire
allows: we switch our own link to the key, require signed input, and wait for the vehicle's HEARTBEAT
signed with it. The key comes from ``--key FILE`` (32 raw bytes / 64 hex characters) or from a
passphrase (``--passphrase``: asked on the terminal, or taken from AEROGRASP_SIGNING_PASSPHRASE), hashed
with SHA-256 as MAVProxy's ``signing setup PASSPHRASE`` does, so both tools give the vehicle the same key;
``--save-key FILE`` keeps the derived key (chmod 600) for ``run --signing-key``. ``--disable`` sends the
all-zero key, which turns signing off.

Exit codes: 0 the vehicle signs with the key; 1 it did not confirm (an untrusted link, a vehicle that
already has another key); 2 bad input (URL, key, file); 3 the link could not open or the vehicle is silent.
"""

from __future__ import annotations

import argparse
import asyncio
import getpass
import hashlib
import os
import sys
import time
from pathlib import Path

from aerocommon.transport.errors import LinkError, LinkUrlError
from aerocommon.transport.url import parse_link_url
from gcs.link.connection import MavConnection
from gcs.link.errors import LinkTimeout
from mavlink_dialect.codec import SigningKeyError, key_from_passphrase, load_signing_key

__all__ = ["PASSPHRASE_ENV", "add_arguments", "main", "provision"]

PASSPHRASE_ENV = "AEROGRASP_SIGNING_PASSPHRASE"
_SIGNING_EPOCH_S = 1420070400
_EXIT_OK, _EXIT_FAILED, _EXIT_BAD_INPUT, _EXIT_LINK = 0, 1, 2, 3


def add_arguments(p: argparse.ArgumentParser) -> None:
    """`aerograsp signing setup ...` (argparse only: cheap to import)."""
    sub = p.add_subparsers(dest="signing_command", required=True, metavar="{setup}",
                           help="setup: provision a key on the vehicle")
    s = sub.add_parser("setup", help="send SETUP_SIGNING over a trusted (USB) link and confirm the vehicle signs")
    s.add_argument("--connect", required=True, metavar="URL", help="the vehicle's link (USB: serial:///dev/ttyACM0)")
    key = s.add_mutually_exclusive_group(required=True)
    key.add_argument("--key", type=Path, metavar="FILE", help="key file: 32 raw bytes or 64 hex characters")
    key.add_argument("--passphrase", action="store_true",
                     help=f"derive the key from a passphrase as MAVProxy does (asked, or ${PASSPHRASE_ENV})")
    key.add_argument("--disable", action="store_true", help="send the all-zero key: the vehicle stops signing")
    s.add_argument("--save-key", type=Path, metavar="FILE", help="write the key (hex, chmod 600) for --signing-key")
    s.add_argument("--target-system", type=int, default=1, metavar="N", help="the vehicle's system id (default 1)")
    s.add_argument("--timeout", type=float, default=5.0, metavar="S", help="wait for the vehicle [s] (default 5)")


def main(args: argparse.Namespace) -> int:
    try:
        parse_link_url(args.connect)
        key = _key(args)
        if args.save_key is not None and not args.disable:
            _save(args.save_key, key)
    except (LinkUrlError, SigningKeyError, ValueError) as exc:
        print(f"aerograsp signing setup: {exc}", file=sys.stderr)
        return _EXIT_BAD_INPUT
    try:
        ok, text = asyncio.run(provision(args.connect, key, target_system=args.target_system, timeout_s=args.timeout))
    except LinkTimeout:
        print(f"aerograsp signing setup: {args.connect}: no HEARTBEAT from system {args.target_system} within "
              f"{args.timeout:g} s (is the vehicle on this link?)", file=sys.stderr)
        return _EXIT_LINK
    except (LinkError, OSError) as exc:
        print(f"aerograsp signing setup: {args.connect}: {exc}", file=sys.stderr)
        return _EXIT_LINK
    print(f"aerograsp signing setup: {text}", file=sys.stdout if ok else sys.stderr)
    return _EXIT_OK if ok else _EXIT_FAILED


async def provision(url: str, key: bytes, *, target_system: int = 1, timeout_s: float = 5.0,
                    attempts: int = 3) -> tuple[bool, str]:
    """Send SETUP_SIGNING with ``key`` to ``target_system`` on ``url``; (confirmed, what happened).

    Raises:
        LinkTimeout: no HEARTBEAT from the vehicle at all (before the key).
        LinkError / OSError: the link could not open.
    """
    async with await MavConnection.open(url, peer_system_id=target_system, peer_timeout_s=None) as conn:
        hb = await conn.wait_heartbeat(timeout_s=timeout_s)
        component = hb.get_srcComponent()
        off = not any(key)
        for _ in range(attempts):
            stamp = int((time.time() - _SIGNING_EPOCH_S) * 100_000)
            conn.send(conn.mav.setup_signing_encode(target_system, component, list(key), stamp))
            conn.codec.set_signing(None if off else key, require_signed=not off)
            try:
                await conn.wait_heartbeat(timeout_s=max(timeout_s / attempts, 1.0))
            except LinkTimeout:
                conn.codec.set_signing(None)  # back to plain, to be heard when we try again
                continue
            if off:
                return True, f"signing disabled on system {target_system}"
            return True, f"system {target_system} now signs with key {fingerprint(key)}"
    return False, (f"system {target_system} did not sign with key {fingerprint(key)} after {attempts} SETUP_SIGNING "
                   "(PX4 takes it only over USB once a key is set, or on any link while signing is off)")


def fingerprint(key: bytes) -> str:
    """A short, non-secret name for a key (first 8 hex of its SHA-256), to compare two ends."""
    return hashlib.sha256(key).hexdigest()[:8]


def _key(args: argparse.Namespace) -> bytes:
    if args.disable:
        return bytes(32)
    if args.key is not None:
        return load_signing_key(args.key)
    phrase = os.environ.get(PASSPHRASE_ENV)
    if phrase is None:
        phrase = getpass.getpass("signing passphrase: ")
    return key_from_passphrase(phrase)


def _save(path: Path, key: bytes) -> None:
    if path.exists():
        msg = f"--save-key {path}: exists (remove it first; a key file is never overwritten)"
        raise ValueError(msg)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
