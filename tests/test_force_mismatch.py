"""Issue 25 item 5: the force loop against a gripper that is not the one it was tuned for.

The controller keeps its nominal model (shrink feed-forward x_a^u = 40.8 mm, its own beta estimate with
T = 4.3 s, Table 2's gains for 190 N/m); the plant's shrink, beta time constant and stiffness (the
force-law coefficients a1, a3) are off by -25 % / +25 %, one at a time and all together."""

from __future__ import annotations

import pytest

from hil_sim.physics.gripper import UgParams
from scenarios.force import run_force_scenario, scenario_summary

BASE = UgParams()
NOMINAL_T_S = BASE.time_constant_s


def _off(f: float, *what: str) -> dict[str, float]:
    out: dict[str, float] = {}
    if "shrink" in what:
        out["x_a_u_m"] = BASE.x_a_u_m * f
    if "tau" in what:
        out["time_constant_s"] = BASE.time_constant_s * f
    if "stiffness" in what:
        out["a1"], out["a3"] = BASE.a1 * f, BASE.a3 * f
    return out


CASES = {f"{'+' if f > 1 else '-'}25% {w}": _off(f, *w.split(",")) for f in (0.75, 1.25)
         for w in ("shrink", "tau", "stiffness", "shrink,tau,stiffness")}


@pytest.mark.parametrize("name", sorted(CASES))
def test_that_the_force_loop_holds_on_a_mismatched_gripper(name: str) -> None:
    run = run_force_scenario(seed=1, duration_s=32.0, ug=BASE.model_copy(update=CASES[name]),
                             beta_model_tau_s=NOMINAL_T_S)
    s = scenario_summary(run)
    assert run.contact_time_s is not None
    assert s["settle_time_s"] is not None and s["settle_time_s"] - run.contact_time_s <= 3.0
    assert s["close_time_s"] is not None and s["close_time_s"] - run.contact_time_s <= 5.0
    assert run.closed_time_s is not None  # the jam completed in force mode
    assert s["force_rms_error_n"] <= 0.1  # exact plant: 0.03 N
    assert s["force_min_during_jam_n"] >= 1.5  # contact kept, never near losing it
    assert s["force_max_n"] <= 3.0  # no spike at closing


def test_that_the_mismatch_is_felt() -> None:
    """The cases differ from the exact plant (the test would show nothing if the parameters were unused)."""
    exact = scenario_summary(run_force_scenario(seed=1, duration_s=32.0, beta_model_tau_s=NOMINAL_T_S))
    soft = scenario_summary(run_force_scenario(seed=1, duration_s=32.0, beta_model_tau_s=NOMINAL_T_S,
                                               ug=BASE.model_copy(update=_off(0.75, "stiffness"))))
    fast = run_force_scenario(seed=1, duration_s=32.0, beta_model_tau_s=NOMINAL_T_S,
                              ug=BASE.model_copy(update=_off(0.75, "tau")))
    assert soft["settle_time_s"] != exact["settle_time_s"]
    assert fast.closed_time_s is not None and fast.closed_time_s < 20.0  # T 3.2 s closes ~5 s earlier
