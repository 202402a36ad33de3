"""Mission errors, split by who is at fault.

`MissionFileError` (the operator's file is wrong) is what `aerograsp validate/run` turn into exit
code 2; `MissionStateError` (the planner was handed an event its current state does not accept) is
a programming or protocol error. Both subclass the matching builtin so callers can catch either.
`from_validation_error` turns a pydantic error into a `MissionFileError` (the mission schema and the
composition root, which validates the `sim:` section with the simulator's model, share it).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from aerocommon.safe_yaml import json_path

__all__ = ["MissionAbort", "MissionError", "MissionFileError", "MissionStateError", "from_validation_error", "json_path"]


class MissionError(Exception):
    """Base of every mission error."""


class MissionFileError(MissionError, ValueError):
    """A mission file breaks a rule.

    Attributes:
        file: the mission file (or "<string>").
        path: JSON-path-like location of the field, e.g. ``$.obstacles[3].semi_axes_m``.
        rule: the rule that was broken, e.g. ``must be > 0``.
        value: the offending value (``None`` when the field is missing).
    """

    def __init__(self, file: Path | str, path: str, rule: str, value: object = None,
                 *, show_value: bool = True) -> None:
        self.file = str(file)
        self.path = path
        self.rule = rule
        self.value = value
        msg = f"{self.file}: {path}: {rule}"
        if show_value:
            msg += f" (got {value!r})"
        super().__init__(msg)


class MissionStateError(MissionError, RuntimeError):
    """An event arrived in a state whose transition table has no entry for it."""

    def __init__(self, mission: str, state: str, event: str) -> None:
        self.mission = mission
        self.state = state
        self.event = event
        msg = f"mission {mission!r}: event {event} is not allowed in state {state}"
        super().__init__(msg)


class MissionAbort(MissionError, RuntimeError):
    """Raised by the IO layer when a mission must stop (carries the reason for the summary)."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


# ------------------------------------------------------------------------------ pydantic -> file error

_RULES: dict[str, str] = {
    "missing": "required field is missing",
    "extra_forbidden": "unknown key (not part of the mission format)",
    "float_parsing": "must be a number",
    "float_type": "must be a number",
    "int_parsing": "must be an integer",
    "int_type": "must be an integer",
    "int_from_float": "must be an integer",
    "string_type": "must be a string",
    "bool_parsing": "must be true or false",
    "bool_type": "must be true or false",
    "tuple_type": "must be a list",
    "list_type": "must be a list",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping",
    "too_short": "has too few items",
    "too_long": "has too many items",
}
_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
# parts pydantic adds to a location (the chosen union member, a validator); not fields of the file
_NOISE = ("SimConfig", "dict[str,any]")


# one definition of a JSON path, shared with the neutral YAML loader
_json_path = json_path


def _rule(err: Mapping[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind in _BOUNDS:
        bound = next(iter(ctx.values()), "?")
        return f"must be {_BOUNDS[kind]} {bound}"
    if kind in ("too_short", "too_long"):
        want = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        return f"must have {want} items"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected', '?')}"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    msg = str(err["msg"])
    return _RULES.get(kind, msg[0].lower() + msg[1:])


def from_validation_error(file: Path | str, exc: ValidationError,
                          prefix: tuple[str | int, ...] = ()) -> MissionFileError:
    """The first error of `exc` as a `MissionFileError` naming file, `$.`path, rule and value.

    `prefix` is where the validated data sits in the file, e.g. ``("sim",)`` for the `sim:` section.
    All of pydantic's errors stay available as ``error.all_errors``.
    """
    errors = exc.errors(include_url=False)
    err = errors[0]
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and (p.startswith("function-") or p in _NOISE)))
    missing = err["type"] == "missing"
    error = MissionFileError(file, _json_path((*prefix, *loc)), _rule(err), None if missing else err.get("input"),
                             show_value=not missing)
    error.all_errors = errors  # type: ignore[attr-defined]
    return error
