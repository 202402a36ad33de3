"""The rules inside the planner's side of gcs (issue 21), checked on the source with `ast`.

* The planner and the mission file are sans-IO: no asyncio, sockets or threads, and nothing of the
  IO layer (gcs.link, gcs.vehicle, gcs.flight) or the outputs (gcs.flightlog, gcs.view).
* The mission file is below the planner: gcs.mission imports nothing of gcs.planner.
* A phase handler takes a context, never the runner: gcs.planner.phases imports neither the runner
  nor the supervisor.
* No import circles among the modules of gcs.planner, gcs.mission, gcs.flight, gcs.flightlog and
  gcs.view (strongly connected components of the import graph).
Every import counts: module level, inside functions, under ``if TYPE_CHECKING:``, and the string
argument of ``importlib.import_module``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gcs.planner", "gcs.mission", "gcs.flight", "gcs.flightlog", "gcs.view")
IO_AND_OUTPUTS = ("asyncio", "socket", "threading", "selectors", "gcs.link", "gcs.vehicle", "gcs.flight",
                  "gcs.flightlog", "gcs.view", "gcs.campaign", "gcs.sysid", "gcs.cli", "gcs.composition")


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports_of(path: Path) -> set[str]:
    """Every module `path` imports (absolute names; `from X import y` yields X and X.y)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the file's own package up
                name = module_name(path)
                package = name if path.name == "__init__.py" else name.rpartition(".")[0]
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.add(node.args[0].value)
    return out


def modules(*packages: str) -> dict[str, Path]:
    found: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((ROOT / Path(*pkg.split("."))).rglob("*.py")):
            found[module_name(path)] = path
    return found


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


@pytest.mark.parametrize("package", ["gcs.planner", "gcs.mission"])
def test_that_the_core_is_sans_io(package: str) -> None:
    bad = [f"{name} imports {imp}" for name, path in modules(package).items() for imp in sorted(imports_of(path))
           if any(_within(imp, f) for f in IO_AND_OUTPUTS)]
    assert bad == []


def test_that_the_mission_file_is_below_the_planner() -> None:
    bad = [f"{name} imports {imp}" for name, path in modules("gcs.mission").items() for imp in imports_of(path)
           if _within(imp, "gcs.planner")]
    assert bad == []


def test_that_phase_handlers_never_see_the_runner() -> None:
    bad = [f"{name} imports {imp}" for name, path in modules("gcs.planner.phases").items() for imp in imports_of(path)
           if _within(imp, "gcs.planner.runner") or _within(imp, "gcs.planner.supervisor")]
    assert bad == []


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's SCCs with more than one member (the import circles)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_that_no_module_of_these_packages_imports_itself_back() -> None:
    mods = modules(*PACKAGES)
    # an import of a package is an import of its __init__ (where a cycle through the package would run)
    graph = {name: {imp for imp in imports_of(path) if imp in mods and imp != name} for name, path in mods.items()}
    assert strongly_connected(graph) == []


def test_that_the_walk_sees_every_kind_of_import(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import importlib\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import gcs.flight.app\n"
                 "def f():\n    from gcs.link import connection\n    importlib.import_module('gcs.view.live')\n")
    assert {"gcs.flight.app", "gcs.link", "gcs.link.connection", "gcs.view.live"} <= imports_of(f)
    assert strongly_connected({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
