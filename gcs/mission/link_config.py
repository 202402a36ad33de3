"""The mission's `link:` section: whether its MAVLink traffic must be signed, and with which key.

``link: {require_signing: true, signing_key_file: keys/vehicle.key}`` makes `aerograsp run` sign
everything it sends and refuse unsigned frames, as ``--signing-key FILE --require-signing`` does; a
relative key path is resolved against the mission file's folder. `check_link` (called by
`validate` and `run` alike, `gcs.flight.commands`; not by `load_mission`, so a flight log's copy of
the mission still reads without the key) reads the key file as the link will: it
must exist, hold 32 raw bytes or 64 hex characters and be private (no group/other access), see
docs/signing.md. `apply_signing` merges the section into the run's typed options (a new copy): the
command line wins over the file for the key; signing is required when either asks for it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, Self, TypeVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from gcs.mission.errors import MissionFileError
from mavlink_dialect.codec import SigningKeyError, load_signing_key

__all__ = ["Link", "SigningOptions", "apply_signing", "check_link", "key_path"]

OptionsT = TypeVar("OptionsT", bound="SigningOptions")


class Link(BaseModel):
    """MAVLink signing policy of the mission (docs/signing.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    require_signing: bool = Field(False, description="Refuse unsigned MAVLink traffic and sign ours; needs a key "
                                  "(signing_key_file or --signing-key); default false.")
    signing_key_file: str | None = Field(None, min_length=1, max_length=4096, description="Signing key file (32 raw "
                                         "bytes or 64 hex chars, chmod 600), relative to the mission file; "
                                         "default none.")

    @model_validator(mode="before")
    @classmethod
    def _no_nul(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("signing_key_file"), str) and "\0" in data["signing_key_file"]:
            msg = "signing_key_file must not contain a NUL character"
            raise ValueError(msg)
        return data


def key_path(link: Link, mission_file: Path | str) -> Path | None:
    """The key file, resolved against the mission file's folder (None without one)."""
    if link.signing_key_file is None:
        return None
    p = Path(link.signing_key_file).expanduser()
    return p if p.is_absolute() else Path(mission_file).parent / p


def check_link(link: Link, mission_file: Path | str) -> None:
    """Refuse a key file that the link could not use (missing, malformed, unsafe permissions).

    Raises:
        MissionFileError: at ``$.link.signing_key_file`` naming the key file and the rule.
    """
    path = key_path(link, mission_file)
    if path is None:
        return
    try:
        load_signing_key(path)
    except SigningKeyError as exc:
        raise MissionFileError(mission_file, "$.link.signing_key_file", str(exc), link.signing_key_file) from None


class SigningOptions(Protocol):
    """What `apply_signing` reads and replaces: `gcs.flight.options.RunOptions` (this file sits below it)."""

    @property
    def signing_key(self) -> Path | None: ...

    @property
    def require_signing(self) -> bool: ...

    def replace(self, *, signing_key: Path | None, require_signing: bool) -> Self: ...


def apply_signing(options: OptionsT, link: Link, mission_file: Path | str) -> OptionsT:
    """The run's options with the mission's `link:` merged in, the key checked now.

    ``signing_key``: ``--signing-key`` wins over ``link.signing_key_file``; ``require_signing``: either
    asks. The GCS link and the embedded simulator both read the result; the key is loaded here, so a
    bad or unsafe key file stops `run` before any port is opened.

    Raises:
        SigningKeyError: signing required without a key, or the key file unusable.
    """
    require = options.require_signing or link.require_signing
    key = options.signing_key if options.signing_key is not None else key_path(link, mission_file)
    if require and key is None:
        msg = ("signed MAVLink traffic is required (--require-signing or $.link.require_signing) but there is no "
               "key: give --signing-key FILE or link.signing_key_file")
        raise SigningKeyError(msg)
    if key is not None:
        load_signing_key(key)
    return options.replace(signing_key=key, require_signing=require)
