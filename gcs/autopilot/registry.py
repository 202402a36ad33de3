"""The autopilot profiles a mission (`vehicle.autopilot`) or `run --autopilot NAME` can choose, by name.

`PROFILES` is a read-only view of the registry (PX4 under ``"px4"``); `register_profile` adds one (a new
autopilot family, or the fake one of the tests); `profile_named` resolves a name, case-insensitively.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from gcs.autopilot.profile import AutopilotProfile
from gcs.autopilot.px4 import PX4

__all__ = ["PROFILES", "profile_named", "register_profile"]

_REGISTRY: dict[str, AutopilotProfile] = {"px4": PX4}
PROFILES: Mapping[str, AutopilotProfile] = MappingProxyType(_REGISTRY)


def register_profile(name: str, profile: AutopilotProfile) -> None:
    """Make `profile` choosable as `name` (lower case). Raises ValueError if the name holds another one."""
    key = name.strip().lower()
    if not key:
        msg = "an autopilot profile needs a name"
        raise ValueError(msg)
    held = _REGISTRY.get(key)
    if held is not None and held is not profile:
        msg = f"autopilot profile {key!r} is already registered ({held.name})"
        raise ValueError(msg)
    _REGISTRY[key] = profile


def profile_named(name: str) -> AutopilotProfile:
    """The profile registered as `name` (any case). Raises ValueError naming the known profiles."""
    profile = _REGISTRY.get(name.strip().lower())
    if profile is None:
        msg = f"unknown autopilot {name!r}; known: {', '.join(sorted(_REGISTRY))}"
        raise ValueError(msg)
    return profile
