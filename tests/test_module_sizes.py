"""Small modules and functions (issue 21): no hand-written module over 400 lines, no function over 60.

Generated code (the mavgen dialect module) is exempt; benchmarks and tests are not checked.
"""

from __future__ import annotations

import ast

from import_graph import PACKAGES, ROOT

GENERATED = {"mavlink_dialect/jamming_gripper.py"}
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 400, 60


def _files() -> list[str]:
    return sorted(p.relative_to(ROOT).as_posix() for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if p.relative_to(ROOT).as_posix() not in GENERATED)


def test_no_module_is_over_400_lines() -> None:
    long = [f"{f}: {n}" for f in _files() if (n := (ROOT / f).read_text(encoding="utf-8").count("\n")) > MAX_MODULE_LINES]
    assert long == []


def test_no_function_is_over_60_lines() -> None:
    long = []
    for f in _files():
        for node in ast.walk(ast.parse((ROOT / f).read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno is not None:
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{f}:{node.lineno} {node.name}: {n}")
    assert long == []
