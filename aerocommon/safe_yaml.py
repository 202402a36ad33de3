"""Reading a YAML file that may be hostile: bounded bytes, strict UTF-8, a limited YAML loader.

Neutral (no GCS or simulator dependency): the GCS's mission loader (`gcs.mission.safe_yaml`, which turns
`YamlInputError` into its `YamlInputError`) and the simulator's ``python -m hil_sim MISSION`` both read
mission files through it.

Limits (each refusal is a `YamlInputError` naming file, JSON path, rule and value):
  * file size <= `MAX_FILE_BYTES`; never read past it (a /dev/zero or a 10 GB file costs nothing).
  * text: UTF-8 (a BOM is allowed), no NUL bytes; a binary file is named as such, with the offset.
  * YAML (PyYAML's SafeLoader, pure Python so the composer can be bounded):
      - nesting depth <= `MAX_DEPTH` (deep flow sequences used to end in RecursionError);
      - at most `MAX_ALIASES` aliases and `MAX_NODES` nodes *counted as expanded*: an alias bomb
        (a billion laughs) is refused at compose time in O(file size), never expanded;
      - duplicate keys in one mapping are refused (YAML says keys are unique; the last used to win);
      - scalars that cannot become a value (a 5000-digit integer, 2001-02-30) are refused.
  * values (`check_values`, also applied by `parse_mission` to data from elsewhere): every float
    finite (`.inf`, `.nan`, `1e400` refused), every number of magnitude <= `MAX_MAGNITUDE`, strings
    <= `MAX_STRING` characters.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
import yaml.reader
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

__all__ = [
    "MAX_ALIASES", "MAX_DEPTH", "MAX_FILE_BYTES", "MAX_MAGNITUDE", "MAX_NODES", "MAX_STRING",
    "YamlInputError", "check_values", "json_path", "load_yaml_file", "load_yaml_text",
]

MAX_FILE_BYTES = 1 << 20  # 1 MiB: the largest bundled mission is ~6 kB
MAX_DEPTH = 32  # the mission format nests 5 levels deep
MAX_ALIASES = 256
MAX_NODES = 100_000  # after alias expansion
MAX_MAGNITUDE = 1e9  # m, s, N, Hz...: nothing physical in a mission is larger; beyond, geometry overflows
MAX_STRING = 10_000
_SHOW = 60  # characters of a bad value shown in a message


class YamlInputError(ValueError):
    """A file (or data) breaks a limit: ``"{file}: {path}: {rule} (got {value!r})"``.

    Attributes:
        file: the file (or "<string>"); path: JSON-path-like location (``$`` for the whole file);
        rule: the limit broken; value: the offending value (shortened); show_value: whether the message shows it.
    """

    def __init__(self, file: Path | str, path: str, rule: str, value: object = None,
                 *, show_value: bool = True) -> None:
        self.file = str(file)
        self.path = path
        self.rule = rule
        self.value = value
        self.show_value = show_value
        msg = f"{self.file}: {path}: {rule}"
        if show_value:
            msg += f" (got {value!r})"
        super().__init__(msg)


def json_path(loc: tuple[object, ...]) -> str:
    """``$.a.b[3]``; a key that is not a plain name is quoted, ``$.flight["\\u0085 "]`` (one printable line)."""
    out = "$"
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        elif isinstance(part, str) and part.isidentifier() and part.isascii():
            out += f".{part}"
        else:
            out += f"[{json.dumps(part if isinstance(part, str) else repr(part))}]"
    return out


class _Refused(yaml.YAMLError):
    """A loader limit, raised from inside the composer/constructor with the node's position."""

    def __init__(self, rule: str, value: Any, node: Node | None) -> None:
        self.rule = rule
        self.value = value
        self.mark = None if node is None else node.start_mark
        super().__init__(rule)


class _NonFinite(float):
    """A float that is not finite, remembering the text it came from (``1e400`` reads as inf)."""

    yaml_text: str


class _LimitedLoader(yaml.SafeLoader):
    """SafeLoader with depth, alias, node-count and duplicate-key limits."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0
        self._weight: dict[int, int] = {}  # id(node) -> nodes it stands for when expanded

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _Refused(f"more than {MAX_ALIASES} aliases (*name)", self._aliases, None)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _Refused(f"nested deeper than {MAX_DEPTH} levels", self._depth, None)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if node is not None and id(node) not in self._weight:
            w = 1
            if isinstance(node, SequenceNode):
                w += sum(self._weight.get(id(c), 1) for c in node.value)
            elif isinstance(node, MappingNode):
                w += sum(self._weight.get(id(k), 1) + self._weight.get(id(v), 1) for k, v in node.value)
            self._weight[id(node)] = w
        if node is not None:
            # an alias adds its whole subtree again: this is what makes a bomb exponential
            if self._weight[id(node)] > MAX_NODES:
                rule = f"more than {MAX_NODES} values once aliases are expanded (an alias bomb?)"
                raise _Refused(rule, self._weight[id(node)], node)
        return node

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node)
                try:
                    if key in seen:
                        raise _Refused("duplicate key (YAML keys must be unique)", key, key_node)
                    seen.add(key)
                except TypeError:
                    continue  # unhashable: PyYAML's own check names it
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_float(self, node: ScalarNode) -> float:
        value = super().construct_yaml_float(node)
        if not math.isfinite(value):
            bad = _NonFinite(value)
            bad.yaml_text = str(node.value)
            return bad
        return value


_LimitedLoader.add_constructor("tag:yaml.org,2002:float", _LimitedLoader.construct_yaml_float)
# YAML 1.1 needs a dot in a float, so `1e400` and `1e3` would be strings that pydantic turns into
# floats later (1e400 -> inf); read them as YAML 1.2 does, as numbers, so the finite check sees them.
_LimitedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


def _short(value: object) -> object:
    if isinstance(value, _NonFinite):
        return value.yaml_text
    if isinstance(value, str) and len(value) > _SHOW:
        return value[:_SHOW] + "..."
    if isinstance(value, bytes) and len(value) > _SHOW:
        return value[:_SHOW] + b"..."
    return value


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


def load_yaml_text(text: str, file: Path | str = "<string>") -> object:
    """Parse YAML text under the limits; `YamlInputError` at ``$`` for anything refused.

    The data is what `yaml.safe_load` gives (mappings, lists, scalars): a caller validates it (pydantic).
    """
    loader: _LimitedLoader | None = None
    try:
        loader = _LimitedLoader(text)  # the reader already refuses control characters
        return loader.get_single_data()
    except _Refused as exc:
        rule = f"{exc.rule} (at {_where(exc.mark)})" if exc.mark is not None else exc.rule
        raise YamlInputError(file, "$", rule, _short(exc.value)) from None
    except yaml.reader.ReaderError as exc:
        rule = f"not YAML text: control character U+{exc.character:04X} at character {exc.position}"
        raise YamlInputError(file, "$", rule, chr(exc.character)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())[:200]
        raise YamlInputError(file, "$", f"not valid YAML at {_where(mark)}: {problem}", show_value=False) from None
    except RecursionError:
        raise YamlInputError(file, "$", f"nested deeper than {MAX_DEPTH} levels", show_value=False) from None
    except (ValueError, OverflowError, TypeError) as exc:
        # the constructor turns scalars into values: int('9'*5000), date(2001, 2, 30), ...
        raise YamlInputError(file, "$", f"a value cannot be read: {str(exc)[:200]}", show_value=False) from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_file(path: Path | str) -> object:
    """Read a YAML file under the size, encoding and YAML limits; return the parsed data."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            if os.fstat(f.fileno()).st_size > MAX_FILE_BYTES:
                raise YamlInputError(path, "$", f"file larger than {MAX_FILE_BYTES} bytes",
                                       os.fstat(f.fileno()).st_size)
            raw = f.read(MAX_FILE_BYTES + 1)  # /dev/zero, a FIFO: st_size says nothing
    except OSError as exc:
        raise YamlInputError(path, "$", f"cannot read file: {exc.strerror}", str(path)) from None
    if len(raw) > MAX_FILE_BYTES:
        raise YamlInputError(path, "$", f"file larger than {MAX_FILE_BYTES} bytes", f">{MAX_FILE_BYTES}")
    return load_yaml_text(_decode(raw, path), path)


def _decode(raw: bytes, path: Path) -> str:
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise YamlInputError(path, "$", f"binary file, not YAML text (NUL byte at offset {nul})", raw[nul:nul + 8])
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        rule = f"not UTF-8 text (encoding error at byte offset {exc.start}: {exc.reason})"
        raise YamlInputError(path, "$", rule, raw[exc.start:exc.start + 8]) from None
    return text


def _walk(data: object, path: str, depth: int = 0) -> Iterator[tuple[str, str, object]]:
    """(JSON path, rule, value) of every value that breaks a value limit."""
    if depth > MAX_DEPTH:
        yield path, f"nested deeper than {MAX_DEPTH} levels", depth
        return
    if isinstance(data, dict):
        for k, v in data.items():
            sub = path + json_path((k,))[1:]
            if isinstance(k, float | int) and not isinstance(k, bool):
                yield from _walk(k, sub, depth + 1)
            yield from _walk(v, sub, depth + 1)
    elif isinstance(data, list | tuple):
        for i, v in enumerate(data):
            yield from _walk(v, f"{path}[{i}]", depth + 1)
    elif isinstance(data, bool):
        return
    elif isinstance(data, float):
        if not math.isfinite(data):
            yield path, "must be a finite number (no .inf, .nan or overflowing literal such as 1e400)", _short(data)
        elif abs(data) > MAX_MAGNITUDE:
            yield path, f"must be within +-{MAX_MAGNITUDE:g}", data
    elif isinstance(data, int):
        if abs(data) > MAX_MAGNITUDE:
            yield path, f"must be within +-{MAX_MAGNITUDE:g}", _short(str(data)) if abs(data) > 10**30 else data
    elif isinstance(data, str | bytes) and len(data) > MAX_STRING:
        yield path, f"longer than {MAX_STRING} characters", _short(data)


def check_values(data: object, file: Path | str = "<string>") -> None:
    """Refuse non-finite or out-of-range numbers and huge strings anywhere in `data`, by JSON path."""
    for path, rule, value in _walk(data, "$"):
        raise YamlInputError(file, path, rule, value)
