"""The JSON Schema of the mission file format (`aerograsp schema`), for editors that complete and check YAML.

Built from the pydantic models themselves (`Mission.model_json_schema()`), so it cannot drift from what
`load_mission` accepts. The `sim:` section is the simulator's own model: the mission format keeps it a
raw mapping (the GCS does not import the simulator), so the composition root passes hil_sim's
`SimConfig` schema in and it is merged here under `$defs/SimConfig`. Use it from an editor with a
modeline such as ``# yaml-language-server: $schema=mission.schema.json`` (VS Code's YAML extension).

The schema is a good editor aid, not the last word: cross-field rules (e.g. cruise altitude >=
safety altitude, the simulator's start position = `home`) are checked by `aerograsp validate`.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path
from typing import Any

from aerocommon.constants import ExitCode
from gcs.mission.schema import Mission

__all__ = ["JSON_SCHEMA_DIALECT", "main", "mission_json_schema"]

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
_SIM_DEF = "SimConfig"


def _rename_refs(node: Any, renames: dict[str, str]) -> Any:
    """A copy of a schema fragment with `#/$defs/OLD` references pointed at `#/$defs/NEW`."""
    if isinstance(node, dict):
        out = {k: _rename_refs(v, renames) for k, v in node.items()}
        ref = out.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/") and ref[8:] in renames:
            out["$ref"] = "#/$defs/" + renames[ref[8:]]
        return out
    if isinstance(node, list):
        return [_rename_refs(v, renames) for v in node]
    return node


def _merge_sim(schema: dict[str, Any], sim_schema: dict[str, Any]) -> None:
    """Put the simulator's schema under `$defs/SimConfig` (its own definitions beside the mission's)."""
    defs: dict[str, Any] = schema.setdefault("$defs", {})
    sim = copy.deepcopy(sim_schema)
    sim_defs: dict[str, Any] = sim.pop("$defs", {})
    # a definition name both models use for different things gets a Sim prefix on the simulator's side
    renames = {n: "Sim" + n for n in sim_defs if n in defs and defs[n] != sim_defs[n]}
    renames.setdefault(_SIM_DEF, _SIM_DEF)
    for name, body in sim_defs.items():
        defs[renames.get(name, name)] = _rename_refs(body, renames)
    defs[_SIM_DEF] = _rename_refs(sim, renames)
    description = schema["properties"]["sim"].get("description", "")
    schema["properties"]["sim"] = {"anyOf": [{"$ref": f"#/$defs/{_SIM_DEF}"}, {"type": "null"}],
                                   "default": None, "description": description}


def mission_json_schema(sim_schema: dict[str, Any] | None = None) -> dict[str, Any]:
    """The mission format as a JSON Schema (draft 2020-12); with `sim_schema` the `sim:` section is typed."""
    schema: dict[str, Any] = {"$schema": JSON_SCHEMA_DIALECT, **Mission.model_json_schema(mode="validation")}
    schema["title"] = "aerograsp mission (format version 1)"
    schema["description"] = ("An aerograsp mission file (YAML). Field meanings and units: docs/missions.md; "
                             "cross-field rules are checked by `aerograsp validate`.")
    if sim_schema is not None:
        _merge_sim(schema, sim_schema)
    return schema


def main(args: argparse.Namespace, sim_schema: dict[str, Any] | None = None) -> int:
    """`aerograsp schema [--out FILE]`: print the schema, or write it to FILE. 0 ok, 2 cannot write."""
    text = json.dumps(mission_json_schema(sim_schema), indent=2, sort_keys=False) + "\n"
    out: Path | None = getattr(args, "out", None)
    if out is None:
        sys.stdout.write(text)
        return ExitCode.OK
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        print(f"aerograsp schema: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    print(f"wrote the mission JSON Schema to {out}")
    return ExitCode.OK
