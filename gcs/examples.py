"""The example missions shipped inside the package (`aerograsp examples [--copy DIR]`).

The wheel carries `missions/*.yaml` as package data (`gcs/_missions`, a link to the repository's
`missions/` folder), so an installed aerograsp has them without a checkout; they are read with
`importlib.resources`, whatever the install (wheel, editable, zip). `--copy DIR` writes them to DIR
so a user can edit and fly them; an existing file is never overwritten.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

import yaml

from aerocommon.constants import ExitCode

__all__ = ["Example", "copy_examples", "main", "shipped_examples"]

_PACKAGE_DIR = "_missions"


@dataclass(frozen=True, slots=True)
class Example:
    """One shipped mission: its file name, the mission's `name` and the first line of its description."""

    file_name: str
    name: str
    summary: str
    resource: Traversable

    def text(self) -> str:
        return self.resource.read_text(encoding="utf-8")


def _summary(text: str) -> tuple[str, str]:
    """(name, one-line summary) from a mission's YAML: its `name`, and `description` or its first comment."""
    data = yaml.safe_load(text)
    name = str(data.get("name", "")) if isinstance(data, dict) else ""
    desc = str(data.get("description", "")) if isinstance(data, dict) else ""
    if not desc:
        comments = [ln.lstrip("# ").strip() for ln in text.splitlines() if ln.startswith("#")]
        desc = comments[0] if comments else ""
    return name, desc.strip().splitlines()[0] if desc.strip() else ""


def shipped_examples() -> list[Example]:
    """The missions in the installed package, sorted by file name."""
    folder = files("gcs").joinpath(_PACKAGE_DIR)
    out = []
    for res in folder.iterdir():
        if res.name.endswith(".yaml"):
            name, summary = _summary(res.read_text(encoding="utf-8"))
            out.append(Example(res.name, name, summary, res))
    return sorted(out, key=lambda e: e.file_name)


def copy_examples(dest: Path, examples: list[Example]) -> tuple[list[Path], list[Path]]:
    """Write the examples into `dest` (created); returns (written, skipped because they exist)."""
    dest.mkdir(parents=True, exist_ok=True)
    written, skipped = [], []
    for ex in examples:
        target = dest / ex.file_name
        if target.exists():
            skipped.append(target)
            continue
        target.write_text(ex.text(), encoding="utf-8")
        written.append(target)
    return written, skipped


def main(args: argparse.Namespace) -> int:
    """List the shipped missions, or copy them to `--copy DIR`. 0 ok; 2 none shipped, or a file exists or cannot be written."""
    examples = shipped_examples()
    if not examples:
        print("aerograsp examples: this installation ships no example missions", file=sys.stderr)
        return ExitCode.BAD_INPUT
    dest: Path | None = getattr(args, "copy", None)
    if dest is None:
        width = max(len(e.file_name) for e in examples)
        for e in examples:
            print(f"{e.file_name:<{width}}  {e.summary or e.name}")
        print(f"\ncopy them with: aerograsp examples --copy DIR   (then: aerograsp run DIR/{examples[0].file_name})")
        return ExitCode.OK
    try:
        written, skipped = copy_examples(dest, examples)
    except OSError as exc:
        print(f"aerograsp examples: cannot write to {dest}: {exc.strerror or exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    for path in written:
        print(f"wrote {path}")
    if skipped:
        names = ", ".join(str(p) for p in skipped)
        print(f"aerograsp examples: not overwritten (already there): {names}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    return ExitCode.OK
