"""`--vary PATH=DIST` specs: parse them and check each path against the mission before anything flies.

Syntax (docs/campaigns.md has examples):
  PATH is a dotted path into the mission file, with ``[i]`` for a list item: ``sim.wind.gust_std_m_s``,
  ``sim.payload.position_m``, ``sim.world.obstacles[5].position_m``, ``sim.wind.steady_m_s[0]``.
  DIST is one of
    ``uniform:LO:HI``   a float drawn uniformly from [LO, HI]
    ``normal:MEAN:STD`` a float drawn from a normal distribution
    ``choice:A,B,C``    one of the listed values (each read as YAML: numbers, true/false, text)
    ``disk:R``          a 2-D offset drawn uniformly within radius R, added to the xy of the field's own
                        value (a list of 2 or 3 numbers); ``disk:R@OTHER.PATH`` centres the disk on the xy
                        of another field instead (e.g. the payload's truth around the operator's estimate)
    ``const:V`` or a bare ``V`` (no colon)  the same value in every run

A path is valid when it names a field of the mission model, whether the file spells it out or leaves it
at its default: it is looked up in the loaded mission with every default filled in (``Mission.model_dump``,
and for ``sim:`` the simulator's model, reached through the composition root's checker). Values are then checked by the mission loader itself, with each distribution's
extremes applied (see `check_values`), so a typo or an out-of-range bound is exit 2, not a failed flight.
"""

from __future__ import annotations

import copy
import difflib
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeAlias

import yaml
from pydantic import BaseModel

from gcs.mission.errors import MissionFileError
from gcs.mission.schema import Mission, parse_mission

__all__ = [
    "Distribution",
    "JsonValue",
    "PathPart",
    "VaryError",
    "VarySpec",
    "apply_overrides",
    "check_specs",
    "effective_tree",
    "get_path",
    "parse_path",
    "parse_vary",
]

PathPart = str | int
# A value in a mission tree (YAML read as JSON types): what a field path names and a distribution draws.
JsonValue: TypeAlias = "None | bool | int | float | str | list[JsonValue] | dict[str, JsonValue]"
# The composition root's `sim_config(mission, file)`: the `sim:` section validated by the simulator's own
# model (the GCS side cannot import it); raises MissionFileError naming `$.sim...`.
SimChecker = Callable[[Mission, str], BaseModel | None]
Kind = Literal["uniform", "normal", "choice", "disk", "const"]
_KINDS: tuple[Kind, ...] = ("uniform", "normal", "choice", "disk", "const")
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


class VaryError(ValueError):
    """A `--vary` spec is malformed or names no field of the mission (exit 2); the message says which."""


@dataclass(frozen=True)
class Distribution:
    """What to draw for one field. ``args`` depend on ``kind`` (see the module docstring)."""

    kind: Kind
    args: tuple[JsonValue, ...]  # floats for uniform, normal and disk (parse_vary makes them so)
    around: tuple[PathPart, ...] | None = None  # disk only: centre on this other field's xy

    def numbers(self) -> tuple[float, ...]:
        """The float parameters of uniform (LO, HI), normal (MEAN, STD) and disk (R)."""
        return tuple(float(a) for a in self.args if isinstance(a, int | float))


@dataclass(frozen=True)
class VarySpec:
    """One `--vary`: the text as given, the parsed path and its distribution."""

    text: str
    path: tuple[PathPart, ...]
    dist: Distribution

    @property
    def name(self) -> str:
        """The path as the user wrote it (the key in `params_json`)."""
        return format_path(self.path)


def format_path(path: tuple[PathPart, ...]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def parse_path(text: str) -> tuple[PathPart, ...]:
    """``sim.world.obstacles[2].size_m`` -> ("sim", "world", "obstacles", 2, "size_m")."""
    if not text:
        raise VaryError("empty field path")
    parts: list[PathPart] = []
    for seg in text.split("."):
        m = _SEGMENT.match(seg)
        if m is None:
            raise VaryError(f"bad field path {text!r}: segment {seg!r} is not NAME or NAME[i]")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts)


def _float(text: str, what: str, spec: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise VaryError(f"--vary {spec}: {what} must be a number (got {text!r})") from None


def _parse_dist(text: str, spec: str) -> Distribution:
    if ":" not in text:
        return Distribution("const", (yaml.safe_load(text),))
    kind, _, rest = text.partition(":")
    if kind not in _KINDS:
        close = difflib.get_close_matches(kind, _KINDS, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise VaryError(f"--vary {spec}: unknown distribution {kind!r}{hint}; one of {', '.join(_KINDS)}")
    if kind in ("uniform", "normal"):
        fields = rest.split(":")
        if len(fields) != 2:
            form = "uniform:LO:HI" if kind == "uniform" else "normal:MEAN:STD"
            raise VaryError(f"--vary {spec}: expected {form}")
        a, b = (_float(f, n, spec) for f, n in zip(fields, ("LO", "HI") if kind == "uniform" else ("MEAN", "STD"),
                                                          strict=True))
        if kind == "uniform" and not a <= b:
            raise VaryError(f"--vary {spec}: uniform needs LO <= HI (got {a}, {b})")
        if kind == "normal" and not b >= 0.0:
            raise VaryError(f"--vary {spec}: normal needs STD >= 0 (got {b})")
        return Distribution(kind, (a, b))
    if kind == "choice":
        options = tuple(yaml.safe_load(o) for o in rest.split(",") if o.strip())
        if not options:
            raise VaryError(f"--vary {spec}: choice needs at least one value (choice:A,B,C)")
        return Distribution("choice", options)
    if kind == "disk":
        radius_text, _, around = rest.partition("@")
        r = _float(radius_text, "radius R", spec)
        if not r >= 0.0:
            raise VaryError(f"--vary {spec}: disk radius must be >= 0 (got {r})")
        return Distribution("disk", (r,), parse_path(around) if around else None)
    return Distribution("const", (yaml.safe_load(rest),))


def parse_vary(text: str) -> VarySpec:
    """Parse one ``PATH=DIST``."""
    path_text, sep, dist_text = text.partition("=")
    if not sep or not dist_text:
        raise VaryError(f"--vary {text}: expected PATH=DIST, e.g. sim.wind.gust_std_m_s=uniform:0:1")
    return VarySpec(text, parse_path(path_text.strip()), _parse_dist(dist_text.strip(), text))


# ------------------------------------------------------------------------------------- paths in a tree


def get_path(tree: JsonValue, path: tuple[PathPart, ...]) -> JsonValue:
    """The value at ``path`` (`KeyError`/`IndexError` when absent, `TypeError` when the tree has no such level)."""
    node = tree
    for p in path:
        if isinstance(node, dict) and isinstance(p, str):
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int):
            node = node[p]
        else:
            msg = f"{format_path(path)}: {type(node).__name__} has no {'item' if isinstance(p, int) else 'field'} {p!r}"
            raise TypeError(msg)
    return node


def point(value: JsonValue, what: str) -> list[float]:
    """A 2-D or 3-D point of the tree as floats (`VaryError` naming `what` otherwise)."""
    if isinstance(value, list) and len(value) in (2, 3) and all(isinstance(v, int | float) for v in value):
        return [float(v) for v in value if isinstance(v, int | float)]
    msg = f"{what} is not a 2-D or 3-D point (got {value!r})"
    raise VaryError(msg)


def _lookup(effective: dict[str, Any], path: tuple[PathPart, ...], file: str, spec: str) -> JsonValue:
    """The field's effective value; a `VaryError` naming file, field and the valid keys when absent."""
    node: JsonValue = effective
    for depth, p in enumerate(path):
        here = format_path(path[:depth]) or "the top level"
        if isinstance(p, int):
            if not isinstance(node, list):
                raise VaryError(f"{file}: --vary {spec}: {here} is not a list (cannot index [{p}])")
            if p >= len(node):
                raise VaryError(f"{file}: --vary {spec}: {format_path(path[:depth + 1])}: index out of range "
                                f"({here} has {len(node)} items)")
            node = node[p]
        else:
            if node is None:
                raise VaryError(f"{file}: --vary {spec}: {here} is absent from the mission (no {here}: section)")
            if not isinstance(node, dict):
                raise VaryError(f"{file}: --vary {spec}: {here} is a value, not a section (no field {p!r})")
            if p not in node:
                close = difflib.get_close_matches(p, list(node), n=1) or [k for k in sorted(node) if k.startswith(p)][:1]
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise VaryError(f"{file}: --vary {spec}: {format_path(path[:depth + 1])}: unknown field ({hint}"
                                f"fields of {here}: {', '.join(sorted(node))})")
            node = node[p]
    return node


def effective_tree(data: dict[str, Any], file: str, sim_checker: SimChecker) -> dict[str, Any]:
    """The mission as the loaders see it, every default filled in (`MissionFileError` when invalid)."""
    mission = parse_mission(data, file)
    out: dict[str, Any] = mission.model_dump(mode="json")
    sim = sim_checker(mission, file)
    out["sim"] = None if sim is None else sim.model_dump(mode="json")
    return out


def apply_overrides(data: dict[str, Any], values: dict[str, Any], effective: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of the mission mapping with each ``path -> value`` set, creating absent sections.

    A list the file leaves at its default is first copied from ``effective`` (the mission with defaults
    filled in), so ``sim.wind.steady_m_s[0]`` works on a file without ``wind:``.
    """
    out = copy.deepcopy(data)
    for name, value in values.items():
        path = parse_path(name)
        node: Any = out
        for depth, p in enumerate(path[:-1]):
            nxt = path[depth + 1]
            missing = (p not in node or node[p] is None) if isinstance(p, str) else False
            if missing:
                node[p] = copy.deepcopy(get_path(effective, path[:depth + 1])) if isinstance(nxt, int) else {}
            node = node[p]
        node[path[-1]] = value
    return out


def _extremes(spec: VarySpec, base: JsonValue) -> list[JsonValue]:
    """Values that bound what the distribution can draw (for the loader's range checks)."""
    d = spec.dist
    if d.kind == "uniform":
        return [d.args[0], d.args[1]]
    if d.kind == "normal":
        return [d.args[0]]
    if d.kind in ("choice", "const"):
        return list(d.args)
    (r,) = d.numbers()
    x, y, *rest = point(base, spec.name)
    return [[x + dx, y + dy, *rest] for dx, dy in ((r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r))]


def check_specs(mission_file: Path, specs: list[VarySpec],
                sim_checker: SimChecker) -> tuple[dict[str, Any], dict[str, Any]]:
    """Check every spec against the mission; return (the file's mapping, the effective tree).

    Raises:
        MissionFileError: the mission file itself is bad.
        VaryError: a path names no field, a disk is put on a field that is not a 2-D/3-D point, a name
            is given twice, or a value the distribution can draw breaks the mission's rules.
    """
    file = str(mission_file)
    try:
        data = yaml.safe_load(mission_file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MissionFileError(file, "$", f"cannot read file: {exc.strerror}", file) from None
    except yaml.YAMLError as exc:
        raise MissionFileError(file, "$", f"not valid YAML: {exc}", show_value=False) from None
    if not isinstance(data, dict):
        raise MissionFileError(file, "$", "top level must be a mapping", type(data).__name__)
    effective = effective_tree(data, file, sim_checker)
    seen: set[str] = set()
    for spec in specs:
        if spec.name in seen:
            raise VaryError(f"--vary {spec.text}: {spec.name} is varied twice")
        seen.add(spec.name)
        base = _lookup(effective, spec.path, file, spec.text)
        if spec.dist.kind == "disk":
            if not (isinstance(base, list) and len(base) in (2, 3) and all(isinstance(v, int | float) for v in base)):
                raise VaryError(f"{file}: --vary {spec.text}: disk needs a 2-D or 3-D point, but {spec.name} is "
                                f"{base!r}")
            if spec.dist.around is not None:
                centre = _lookup(effective, spec.dist.around, file, spec.text)
                if not (isinstance(centre, list) and len(centre) >= 2):
                    raise VaryError(f"{file}: --vary {spec.text}: disk centre {format_path(spec.dist.around)} is "
                                    f"not a point (got {centre!r})")
                base = [centre[0], centre[1], *base[2:]]
        for value in _extremes(spec, base):
            try:
                effective_tree(apply_overrides(data, {spec.name: value}, effective), file, sim_checker)
            except MissionFileError as exc:
                raise VaryError(f"--vary {spec.text}: with {spec.name} = {value!r}: {exc}") from None
    return data, effective
