"""`--signing-key FILE` / `--require-signing` of `aerograsp run` and `identify`, as MavConnection options.

With a key the GCS signs everything it sends and drops frames whose signature is wrong or replayed;
`--require-signing` also drops unsigned frames (the vehicle must sign too). The key file must hold
32 raw bytes or 64 hex characters and be private (chmod 600), see docs/signing.md.
"""

from __future__ import annotations

from typing import Any

from mavlink_dialect.codec import SigningKeyError, load_signing_key

__all__ = ["SigningKeyError", "link_signing_options"]


def link_signing_options(args: Any) -> dict[str, Any]:
    """Keyword arguments for `MavConnection(...)`/`open(...)` from parsed CLI arguments."""
    path = getattr(args, "signing_key", None)
    require = bool(getattr(args, "require_signing", False))
    if path is None:
        if require:
            msg = "--require-signing needs --signing-key FILE"
            raise SigningKeyError(msg)
        return {}
    return {"signing_key": load_signing_key(path), "require_signed": require}
