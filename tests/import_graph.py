"""The project's import graph, read from the source with `ast` (the layer and circle tests share it).

Every ``import`` and ``from ... import`` counts (function-level and ``TYPE_CHECKING`` ones included,
relative ones resolved), and so does every string literal that can only name a project module
(``importlib.import_module("gcs.x")``, ``__import__``, the CLI's handler table): a late or dynamic import
cannot hide a crossing or a circle. A package's ``__init__`` is a module of its own.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gcs", "hil_sim", "aerocommon", "mavlink_dialect", "scenarios", "gripper_node")
_DOTTED = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+")  # a string that can only be a module path


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """module name -> file, for every module of `packages` (dotted names, e.g. "gcs.planner")."""
    mods: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((root / Path(*pkg.split("."))).rglob("*.py")):
            mods[module_name(path, root)] = path
    return mods


def within(name: str, prefix: str) -> bool:
    """`name` is the module `prefix` or inside it."""
    return name == prefix or name.startswith(prefix + ".")


def resolve(name: str, mods: dict[str, Path]) -> str | None:
    """The longest project module that `name` (a module or module.attribute) starts with."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def imported_modules(path: Path, root: Path = ROOT) -> Iterator[str]:
    """Every module name `path` imports (`from X import y` yields X and X.y), at any depth of its tree."""
    module = module_name(path, root)
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            yield source
            yield from (f"{source}.{a.name}" for a in node.names)
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str) and _DOTTED.fullmatch(node.value)
              and node.value.split(".")[0] in PACKAGES):
            yield node.value  # importlib.import_module("gcs.x"), __import__, handler tables


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    mods = project_modules(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for module, path in mods.items():
        for target in imported_modules(path, root):
            resolved = resolve(target, mods)
            if resolved is not None and resolved != module:
                graph[module].add(resolved)
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found
