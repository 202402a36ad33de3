"""hil_sim's inner layers: config <- physics <- px4 <- server (no circle anywhere: tests/test_import_cycles.py).

Each layer imports only the layers to its left (plus aerocommon, mavlink_dialect and third-party
packages). Every import counts: module-level, function-level, under ``TYPE_CHECKING``, and the string
given to ``importlib.import_module`` / ``__import__``. The physics steps an injected controller, so it
must not import the autopilot: the last tests fly a Simulation on a controller of the test's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pytest
from import_graph import imported_modules, module_name

from aerocommon.types import Vec3
from hil_sim.config.sim import PayloadConfig, SimConfig
from hil_sim.physics.simulation import Quat, Simulation

ROOT = Path(__file__).resolve().parents[1]
HIL = ROOT / "hil_sim"
LAYERS = ("config", "physics", "px4", "server")  # each may import those before it
OUTSIDE_OK = {"aerocommon", "mavlink_dialect"}  # the neutral packages below hil_sim


def _module_name(path: Path) -> str:
    return module_name(path)


def _layer(module: str) -> str | None:
    """The hil_sim layer a module belongs to (None: the package root or its __main__)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def _hil_modules() -> list[Path]:
    return sorted(HIL.rglob("*.py"))


def test_that_every_module_belongs_to_a_layer() -> None:
    loose = [_module_name(f) for f in _hil_modules() if _layer(_module_name(f)) is None]
    assert sorted(loose) == ["hil_sim", "hil_sim.__main__"]  # the package and its entry point only


@pytest.mark.parametrize("layer", LAYERS)
def test_that_a_layer_imports_only_the_layers_before_it(layer: str) -> None:
    allowed = set(LAYERS[: LAYERS.index(layer) + 1])
    wrong = []
    for f in _hil_modules():
        if _layer(_module_name(f)) != layer:
            continue
        for target in imported_modules(f):
            top = target.split(".")[0]
            if top == "hil_sim":
                to = _layer(target)
                if to is None and target != "hil_sim" or to is not None and to not in allowed:
                    wrong.append(f"{f.relative_to(ROOT)} imports {target}")
            elif top == "gcs" or top in ("scenarios", "benchmarks"):
                wrong.append(f"{f.relative_to(ROOT)} imports {target}")
    assert not wrong, "\n".join(wrong)


def test_that_the_walk_sees_function_level_type_checking_and_importlib_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "hil_sim" / "physics"
    pkg.mkdir(parents=True)
    f = pkg / "probe.py"
    f.write_text(
        "from typing import TYPE_CHECKING\n"
        "import importlib\n"
        "if TYPE_CHECKING:\n    from hil_sim.px4.commander import Commander\n"
        "def f():\n    from ..server import clock\n    return importlib.import_module('hil_sim.px4.streams')\n"
        "g = __import__('gcs.flight')\n"
    )
    seen = set(imported_modules(f, root=tmp_path))
    assert {"hil_sim.px4.commander", "hil_sim.server", "hil_sim.server.clock", "hil_sim.px4.streams",
            "gcs.flight"} <= seen


# ------------------------------------------------------------------ the physics steps what it is given

class _Lift:
    """A controller of the test's own: equal thrust on every rotor, a given multiple of the weight."""

    def __init__(self, cfg: SimConfig, weight_factor: float | None) -> None:
        v = cfg.vehicle
        self._per_rotor_n = None if weight_factor is None else (
            weight_factor * v.mass_kg * cfg.physics.gravity_m_s2 / v.rotor_count)
        self._rotors = v.rotor_count
        self.calls: list[float] = []
        self.armed = weight_factor is not None
        self.landed = True

    def update(self, t_s: float, pos_m: Vec3, vel_m_s: Vec3, q_wxyz: Quat,
               rates_flu_rad_s: Vec3) -> Sequence[float] | None:
        self.calls.append(t_s)
        self.landed = pos_m[2] < 0.2
        return None if self._per_rotor_n is None else [self._per_rotor_n] * self._rotors


@pytest.mark.parametrize(("factor", "climbs"), [(1.3, True), (None, False)])
def test_that_the_simulation_steps_an_injected_controller(factor: float | None, climbs: bool) -> None:
    cfg = SimConfig(payload=PayloadConfig(enabled=False))
    lift = _Lift(cfg, factor)
    with Simulation(cfg, seed=0, controller=lift, egl=False) as sim:
        z0 = sim.truth().position_m[2]
        sim.step_for(1.0)
        tr = sim.truth()
        assert sim.flight is lift
        assert len(lift.calls) == cfg.physics.control_hz  # once per control period
        assert lift.calls[:2] == pytest.approx([0.0, 1.0 / cfg.physics.control_hz])
        assert (tr.position_m[2] - z0 > 0.5) is climbs  # 0.3 g up for ~0.9 s after spin-up: ~1 m
        assert tr.armed is lift.armed and tr.landed is lift.landed  # the truth reports the controller's
