"""The rules inside the planner's side of gcs (issue 21), checked on the source with `ast`.

* The planner and the mission file are sans-IO: no asyncio, sockets or threads, and nothing of the
  IO layer (gcs.link, gcs.vehicle, gcs.flight) or the outputs (gcs.flightlog, gcs.view).
* The mission file is below the planner: gcs.mission imports nothing of gcs.planner.
* A phase handler takes a context, never the runner: gcs.planner.phases imports neither the runner
  nor the supervisor.
(No import circles anywhere: tests/test_import_cycles.py.)
Every import counts: module level, inside functions, under ``if TYPE_CHECKING:``, and the string
argument of ``importlib.import_module``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from import_graph import imported_modules, project_modules, within

IO_AND_OUTPUTS = ("asyncio", "socket", "threading", "selectors", "gcs.link", "gcs.vehicle", "gcs.flight",
                  "gcs.flightlog", "gcs.view", "gcs.campaign", "gcs.sysid", "gcs.cli", "gcs.composition")


def imports_of(path: Path, root: Path | None = None) -> set[str]:
    return set(imported_modules(path) if root is None else imported_modules(path, root))


def modules(*packages: str) -> dict[str, Path]:
    return project_modules(packages=packages)


@pytest.mark.parametrize("package", ["gcs.planner", "gcs.mission"])
def test_that_the_core_is_sans_io(package: str) -> None:
    bad = [f"{name} imports {imp}" for name, path in modules(package).items() for imp in sorted(imports_of(path))
           if any(within(imp, f) for f in IO_AND_OUTPUTS)]
    assert bad == []


def test_that_the_mission_file_is_below_the_planner() -> None:
    bad = [f"{name} imports {imp}" for name, path in modules("gcs.mission").items() for imp in imports_of(path)
           if within(imp, "gcs.planner")]
    assert bad == []


def test_that_phase_handlers_never_see_the_runner() -> None:
    bad = [f"{name} imports {imp}" for name, path in modules("gcs.planner.phases").items() for imp in imports_of(path)
           if within(imp, "gcs.planner.runner") or within(imp, "gcs.planner.supervisor")]
    assert bad == []


def test_that_the_walk_sees_every_kind_of_import(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import importlib\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import gcs.flight.app\n"
                 "def f():\n    from gcs.link import connection\n    importlib.import_module('gcs.view.live')\n")
    assert {"gcs.flight.app", "gcs.link", "gcs.link.connection", "gcs.view.live"} <= imports_of(f, tmp_path)
