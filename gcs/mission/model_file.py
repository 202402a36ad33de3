"""`aerograsp run --model FILE`: fly the MPC with an identified model instead of Table 1's.

The file is what `aerograsp identify --output FILE` writes (`mpc: {model: {k: [...], tau_s: [...]}}`); it
replaces the mission's `mpc.model`, nothing else. A bad file is a `MissionFileError` naming the file,
the field and the value, like a bad mission.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from gcs.mission.errors import MissionFileError, from_validation_error
from gcs.mission.safe_yaml import load_yaml_file
from gcs.mission.schema import Mission
from gcs.mpc.config import ModelGains

__all__ = ["apply_model_file"]


def apply_model_file(mission: Mission, path: Path | str) -> Mission:
    """The mission with `mpc.model` from the identified model file at `path`."""
    data = load_yaml_file(path)
    if not isinstance(data, dict) or not isinstance(data.get("mpc"), dict) or "model" not in data["mpc"]:
        raise MissionFileError(path, "$.mpc.model", "the file must hold mpc: {model: {k: [...], tau_s: [...]}} "
                               "(as `aerograsp identify --output` writes)", data if not isinstance(data, dict) else None)
    extra = sorted(set(data) - {"mpc"}) + sorted(f"mpc.{k}" for k in set(data["mpc"]) - {"model"})
    if extra:
        raise MissionFileError(path, f"$.{extra[0]}", "a model file holds only mpc.model", None, show_value=False)
    try:
        gains = ModelGains.model_validate(data["mpc"]["model"])
    except ValidationError as exc:
        raise from_validation_error(path, exc, prefix=("mpc", "model")) from None
    return mission.model_copy(update={"mpc": mission.mpc.model_copy(update={"model": gains})})
