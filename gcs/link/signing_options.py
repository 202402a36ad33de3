"""`--signing-key FILE` / `--require-signing` of `aerograsp run` and `identify`, as MavConnection options.

With a key the GCS signs everything it sends and drops frames whose signature is wrong or replayed;
`--require-signing` also drops unsigned frames (the vehicle must sign too). The key file must hold
32 raw bytes or 64 hex characters and be private (chmod 600), see docs/signing.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import TypedDict

from mavlink_dialect.codec import SigningKeyError, load_signing_key

__all__ = ["SigningKeyError", "SigningOptions", "link_signing_options"]


class SigningOptions(TypedDict, total=False):
    """The signing keyword arguments of `MavConnection(...)` / `MavConnection.open(...)`."""

    signing_key: bytes | None
    require_signed: bool


def link_signing_options(key_path: Path | None, require: bool) -> SigningOptions:
    """Keyword arguments for `MavConnection(...)`/`open(...)`: none without a key, else the loaded key.

    Raises:
        SigningKeyError: ``require`` without a key, or a key file that is unreadable, malformed or not private.
    """
    if key_path is None:
        if require:
            msg = "--require-signing needs --signing-key FILE"
            raise SigningKeyError(msg)
        return {}
    return {"signing_key": load_signing_key(key_path), "require_signed": require}
