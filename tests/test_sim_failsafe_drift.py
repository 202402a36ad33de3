"""The autopilot's own phases flown on the estimate (issue 24 item 5): what a real vehicle's drift does to them.

Sans-IO (real pybullet physics, the flight stack on the EKF2 model, no sockets), on ``px4`` and
``px4_gps``: a HOLD beside a pillar, offboard loss, data-link loss, RC loss, a POSCTL takeover and
AUTO.LAND. Each records the truth's horizontal drift over the phase (or the touchdown error) and the
minimum clearance; docs/simulator.md has the table (``pytest -s`` prints it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest
from test_sim_realism_failsafe import Flight

from aerocommon.px4 import Px4Mode

PILLAR = {"shape": "cylinder", "name": "pillar", "position_m": (1.5, 0.0, 1.3), "radius_m": 0.25, "height_m": 2.6}
START_CLEARANCE_M = 1.5 - 0.25 - 0.315  # pillar axis - its radius - the hull's radius
HOLD_S = 30.0


@dataclass(frozen=True)
class Outcome:
    mode: Px4Mode
    drift_m: float  # max truth horizontal distance from where the phase began (or touchdown error)
    start_clearance_m: float  # when the phase began
    min_clearance_m: float  # during the phase
    collisions: int  # during the phase
    landed: bool


def _fly(preset: str, scenario: str, seed: int) -> Outcome:
    kw: dict[str, Any] = {"preset": preset, "seed": seed, "world": {"obstacles": [PILLAR]}}
    if scenario == "offboard_loss":
        kw["pilot"] = {"rc_present": True}  # COM_OBL_RC_ACT 0: Position mode with RC
    elif scenario == "data_link_loss":
        kw["params"] = {"NAV_DLL_ACT": 1, "COM_DL_LOSS_T": 5.0, "COM_FAIL_ACT_T": 1.0}
    elif scenario == "rc_loss":
        kw["pilot"] = {"script": [{"t_s": 4.0, "action": "rc_loss"}]}  # NAV_RCL_ACT 2: Return
        kw["params"] = {"COM_RCL_EXCEPT": 0, "RTL_RETURN_ALT": 2.0}
    elif scenario == "posctl":
        kw["pilot"] = {"script": [{"t_s": 4.0, "action": "posctl"}]}
    f = Flight(**kw)
    try:
        f.start()  # OFFBOARD at (0, 0, 2) m, 3.5 s
        sim, c = f.sim, f.ap.commander
        x0, y0, _ = sim.truth().position_m
        if scenario == "hold":
            f.offboard_stream = False
            assert c.set_mode(sim.t_s, Px4Mode.AUTO_LOITER).accepted
        elif scenario == "offboard_loss":
            f.offboard_stream = False
        elif scenario == "data_link_loss":
            f.heartbeats = False
        elif scenario == "land":
            f.offboard_stream = False
            assert c.land(sim.t_s).accepted
        drift, clear0, hits0 = 0.0, sim.clearance_m, sim.collisions
        clear = clear0
        for _ in range(round(HOLD_S * 10)):
            f.run(0.1)
            clear = min(clear, sim.clearance_m)
            x, y, _ = sim.truth().position_m
            if not c.armed and scenario in ("land", "rc_loss"):
                break
            drift = max(drift, math.hypot(x - x0, y - y0))
        if scenario in ("land", "rc_loss"):  # touchdown error against the land point / home (0, 0)
            x, y, _ = sim.truth().position_m
            drift = math.hypot(x - x0, y - y0) if scenario == "land" else math.hypot(x, y)
        return Outcome(c.mode, drift, clear0, clear, sim.collisions - hits0, not c.armed)
    finally:
        f.close()


EXPECT = {"hold": Px4Mode.AUTO_LOITER, "offboard_loss": Px4Mode.POSCTL, "data_link_loss": Px4Mode.AUTO_LOITER,
          "rc_loss": Px4Mode.AUTO_RTL, "posctl": Px4Mode.POSCTL, "land": Px4Mode.AUTO_LAND}
BOUND_M = {"px4": 0.25, "px4_gps": 6.0}  # what the estimate's error allows (3 cm / 1.5 m std sensors)


@pytest.mark.parametrize("scenario", list(EXPECT))
@pytest.mark.parametrize("preset", ["px4", "px4_gps"])
def test_that_the_autopilots_own_phases_drift_by_the_estimates_error(preset: str, scenario: str) -> None:
    o = _fly(preset, scenario, seed=1)
    print(f"\n{preset:8s} {scenario:15s} mode {o.mode.name:12s} drift {o.drift_m:.3f} m  clearance "
          f"{o.start_clearance_m:.3f} -> min {o.min_clearance_m:.3f} m  collisions {o.collisions}  landed {o.landed}")
    if scenario in ("land", "rc_loss"):
        assert o.landed, f"{scenario}: did not land within {HOLD_S} s"
    else:
        assert o.mode is EXPECT[scenario]
    assert o.drift_m < BOUND_M[preset]
    assert o.min_clearance_m <= o.start_clearance_m <= START_CLEARANCE_M + 0.05  # measured (the pillar is in range)
    if preset == "px4":  # cm-level: the hold beside the pillar keeps its clearance
        assert o.min_clearance_m > START_CLEARANCE_M - 0.15 and o.collisions == 0
