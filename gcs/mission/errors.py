"""Mission errors, split by who is at fault.

`MissionFileError` (the operator's file is wrong) is what `aerograsp validate/run` turn into exit
code 2; `MissionStateError` (the planner was handed an event its current state does not accept) is
a programming or protocol error. Both subclass the matching builtin so callers can catch either.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["MissionAbort", "MissionError", "MissionFileError", "MissionStateError"]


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

    def __init__(self, file: Path | str, path: str, rule: str, value: Any = None,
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
