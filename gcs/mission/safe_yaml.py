"""The mission file's hostile-input limits, as `MissionFileError`s (exit 2).

The loader itself is neutral (`aerocommon.safe_yaml`: size, strict UTF-8, depth, alias-bomb,
duplicate-key, non-finite and overflow limits; the simulator reads mission files through it too);
this module only turns its `YamlInputError` into the GCS's `MissionFileError` (file, path, rule, value).
"""

from __future__ import annotations

from pathlib import Path

from aerocommon import safe_yaml as _neutral
from aerocommon.safe_yaml import (
    MAX_ALIASES,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_MAGNITUDE,
    MAX_NODES,
    MAX_STRING,
    YamlInputError,
)
from gcs.mission.errors import MissionFileError

__all__ = [
    "MAX_ALIASES", "MAX_DEPTH", "MAX_FILE_BYTES", "MAX_MAGNITUDE", "MAX_NODES", "MAX_STRING",
    "as_mission_error", "check_values", "load_yaml_file", "load_yaml_text",
]


def as_mission_error(exc: YamlInputError) -> MissionFileError:
    return MissionFileError(exc.file, exc.path, exc.rule, exc.value, show_value=exc.show_value)


def load_yaml_text(text: str, file: Path | str = "<string>") -> object:
    """Parse YAML text under the limits of `aerocommon.safe_yaml`."""
    try:
        return _neutral.load_yaml_text(text, file)
    except YamlInputError as exc:
        raise as_mission_error(exc) from None


def load_yaml_file(path: Path | str) -> object:
    """Read a mission file under the size, encoding and YAML limits; return the parsed data."""
    try:
        return _neutral.load_yaml_file(path)
    except YamlInputError as exc:
        raise as_mission_error(exc) from None


def check_values(data: object, file: Path | str = "<string>") -> None:
    """Refuse non-finite or out-of-range numbers and huge strings anywhere in `data`, by JSON path."""
    try:
        _neutral.check_values(data, file)
    except YamlInputError as exc:
        raise as_mission_error(exc) from None
