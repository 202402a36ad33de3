"""The mission JSON Schema (`aerograsp schema`) accepts every shipped mission and rejects what `load_mission` rejects."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from gcs.mission.json_schema import JSON_SCHEMA_DIALECT, mission_json_schema
from hil_sim.config.sim import SimConfig

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "missions").glob("*.yaml"))


@pytest.fixture(scope="module")
def validator() -> jsonschema.protocols.Validator:
    schema = mission_json_schema(SimConfig.model_json_schema())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)  # a valid draft 2020-12 schema
    return cls(schema)


def _load(path: Path) -> Any:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def test_the_schema_is_draft_2020_12_with_a_typed_sim_section() -> None:
    schema = mission_json_schema(SimConfig.model_json_schema())
    assert schema["$schema"] == JSON_SCHEMA_DIALECT
    assert schema["properties"]["sim"]["anyOf"][0] == {"$ref": "#/$defs/SimConfig"}
    assert "WorldConfig" in schema["$defs"] and "Mission" not in schema["$defs"]
    json.dumps(schema)  # plain JSON
    assert "sim" not in mission_json_schema()["$defs"]  # without the simulator: a raw mapping


def test_there_are_shipped_missions() -> None:
    assert {p.name for p in SHIPPED} >= {"parking_garage.yaml", "scenario1.yaml", "scenario2.yaml", "scenario3.yaml"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_mission_validates(path: Path, validator: jsonschema.protocols.Validator) -> None:
    errors = [f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in validator.iter_errors(_load(path))]
    assert errors == []


@pytest.mark.parametrize("name", ["unknown_key.yaml", "wrong_type.yaml", "missing_field.yaml", "no_version.yaml"])
def test_bad_missions_are_refused_like_load_mission_refuses_them(name: str,
                                                                 validator: jsonschema.protocols.Validator) -> None:
    assert not validator.is_valid(_load(ROOT / "tests" / "data" / "missions" / name))


def test_a_typo_in_the_sim_section_is_caught(validator: jsonschema.protocols.Validator) -> None:
    data = _load(ROOT / "missions" / "parking_garage.yaml")
    data["sim"]["wind"] = {"gust_std_ms": 1.0}  # gust_std_m_s
    best = jsonschema.exceptions.best_match(validator.iter_errors(data))
    assert best is not None and "gust_std_ms" in best.message
    assert list(best.absolute_path) == ["sim", "wind"]
