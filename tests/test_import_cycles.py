"""No import circles among the project's modules (issue 21): strongly connected components of the import graph
(`import_graph.py`: function-level imports and importlib strings included)."""

from __future__ import annotations

from pathlib import Path

from import_graph import circles, import_graph


def test_no_import_circles() -> None:
    assert circles(import_graph()) == []


def test_the_walk_finds_a_circle(tmp_path: Path) -> None:
    pkg = tmp_path / "gcs"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from gcs.b import g\n")
    (pkg / "b.py").write_text("import importlib\nM = importlib.import_module('gcs.c')\n")
    (pkg / "c.py").write_text("from . import a\n")
    assert circles(import_graph(tmp_path)) == [["gcs.a", "gcs.b", "gcs.c"]]
