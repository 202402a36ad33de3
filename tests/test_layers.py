"""The dependency rule of DESIGN.md, checked on the source: the simulator and the GCS never import each other.

Layers (each may import those to its right): composition root -> {gcs, hil_sim} -> aerocommon ->
mavlink_dialect. `scenarios` and `benchmarks` sit above both sides, like the composition root. The
walk reads every ``import`` and ``from ... import`` with `ast`, including those inside functions and
``if TYPE_CHECKING:`` blocks, so a late import cannot hide a crossing.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from import_graph import imported_modules, project_modules, within

ROOT = Path(__file__).resolve().parents[1]

# The composition root: the only gcs modules that may import hil_sim (their docstrings say so).
COMPOSITION_ROOT = {"gcs/cli.py", "gcs/composition.py"}

FORBIDDEN: dict[str, set[str]] = {
    "aerocommon": {"gcs", "hil_sim", "scenarios", "benchmarks", "gripper_node"},
    "mavlink_dialect": {"gcs", "hil_sim", "aerocommon", "scenarios", "benchmarks", "gripper_node"},
    "hil_sim": {"gcs", "scenarios", "benchmarks", "gripper_node"},
    "gcs": {"hil_sim", "scenarios", "benchmarks", "gripper_node"},
    # the vehicle-side node: beside any autopilot, it may use the simulator's sans-IO UG model only
    "gripper_node": {"gcs", "hil_sim", "scenarios", "benchmarks"},
}
# (package, imported module) pairs allowed although the top-level package is forbidden.
ALLOWED_MODULES = {("gripper_node", "hil_sim.physics.gripper")}


def _imports_with_lines(path: Path) -> set[tuple[int, str]]:
    """(line, module) for every absolute import in a file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: set[tuple[int, str]] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add((node.lineno, node.module))
    return out


def imported_packages(path: Path) -> set[tuple[int, str]]:
    """(line, top-level package) for every absolute import in a file."""
    return {(line, module.split(".")[0]) for line, module in _imports_with_lines(path)}


def crossings(package: str) -> list[str]:
    found = []
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for line, module in _imports_with_lines(path):
            top = module.split(".")[0]
            if top not in FORBIDDEN[package] or (package, module) in ALLOWED_MODULES:
                continue
            if top in ("hil_sim", "gripper_node") and rel in COMPOSITION_ROOT:
                continue
            found.append(f"{rel}:{line} imports {module}")
    return sorted(found)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_crosses_a_layer(package: str) -> None:
    assert crossings(package) == []


def test_the_walk_sees_late_imports(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from hil_sim.server.server import SimServer\n    import gcs.flight.app\n")
    assert {top for _, top in imported_packages(f)} == {"hil_sim", "gcs"}


def test_composition_root_says_so() -> None:
    for rel in COMPOSITION_ROOT:
        doc = ast.get_docstring(ast.parse((ROOT / rel).read_text(encoding="utf-8"))) or ""
        assert "composition root" in doc, f"{rel}'s docstring must say it is the composition root"


# ------------------------------------------------------------------ inside gcs (issue 21, DESIGN.md's tree)
# Which other gcs sub-packages each one may import (the rest of gcs is forbidden); aerocommon and
# mavlink_dialect are always allowed. The apps on top (cli, composition, campaign) are unrestricted.
GCS_ALLOWED: dict[str, set[str]] = {
    "gcs.autopilot": set(),
    "gcs.link": set(),
    "gcs.mpc": set(),
    "gcs.force": set(),
    "gcs.control": set(),
    "gcs.perception": set(),
    "gcs.vehicle": {"gcs.link", "gcs.autopilot"},
    "gcs.mission": {"gcs.autopilot", "gcs.control", "gcs.force", "gcs.mpc", "gcs.perception"},  # component configs
    "gcs.planner": {"gcs.mission", "gcs.autopilot", "gcs.control", "gcs.force", "gcs.mpc", "gcs.perception"},
    "gcs.flightlog": {"gcs.mission", "gcs.planner"},
    "gcs.view": {"gcs.flightlog", "gcs.link", "gcs.mission", "gcs.perception", "gcs.planner"},
    "gcs.flight": {"gcs.autopilot", "gcs.flightlog", "gcs.link", "gcs.mission", "gcs.mpc", "gcs.perception",
                   "gcs.planner", "gcs.vehicle", "gcs.view"},
    # identify flies under run's rules: flight's preflight checks and link watch, the planner's yield rule
    "gcs.sysid": {"gcs.autopilot", "gcs.flight", "gcs.link", "gcs.mission", "gcs.mpc", "gcs.planner", "gcs.vehicle"},
}
# Sans-IO: no event loop, sockets or threads (the camera sources are perception's IO edge).
SANS_IO = ("gcs.autopilot", "gcs.mpc", "gcs.force", "gcs.control", "gcs.mission", "gcs.planner")
SANS_IO_EDGES = {"gcs.perception.sources", "gcs.perception.realsense"}
IO_MODULES = ("asyncio", "socket", "threading", "selectors", "serial")


def _gcs_package(module: str) -> str:
    return ".".join(module.split(".")[:2])


@pytest.mark.parametrize("package", sorted(GCS_ALLOWED))
def test_gcs_packages_import_only_what_is_below_them(package: str) -> None:
    allowed = GCS_ALLOWED[package] | {package}
    wrong = sorted(f"{name} imports {target}" for name, path in project_modules(packages=(package,)).items()
                   for target in imported_modules(path)
                   if target.split(".")[0] == "gcs" and target != "gcs" and _gcs_package(target) not in allowed)
    assert wrong == []


@pytest.mark.parametrize("package", [*SANS_IO, "gcs.perception"])
def test_the_core_is_sans_io(package: str) -> None:
    wrong = sorted(f"{name} imports {target}" for name, path in project_modules(packages=(package,)).items()
                   if name not in SANS_IO_EDGES for target in imported_modules(path)
                   if any(within(target, io) for io in IO_MODULES))
    assert wrong == []


def test_every_gcs_package_has_a_rule() -> None:
    packages = {p.name for p in (ROOT / "gcs").iterdir() if (p / "__init__.py").exists()}
    apps = {"campaign"}  # applications on top, like the composition root
    assert {f"gcs.{p}" for p in packages - apps} == set(GCS_ALLOWED)
