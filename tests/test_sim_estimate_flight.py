"""The simulated autopilot flies on what PX4 knows (issue 24): a position hold wanders by the estimate's error.

Sans-IO: the real physics (pybullet DIRECT) flown by the flight stack and commander behind an
:class:`~hil_sim.px4.autopilot.Autopilot`, no sockets. The hold is AUTO.LOITER after a take-off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerocommon.px4 import Px4Mode
from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import SimConfig
from hil_sim.px4.autopilot import Autopilot
from hil_sim.px4.vehicle import px4_simulation


def _hold(preset: str, hold_s: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(truth xy, estimate xy) at 10 Hz over ``hold_s`` of hold after a 2 m take-off and 4 s settling."""
    cfg = SimConfig(realism=RealismConfig(preset=preset), payload={"enabled": False})  # type: ignore[arg-type]
    with px4_simulation(cfg, seed, egl=False) as sim:
        ap = Autopilot(sim)
        ap.tick()
        assert ap.commander.arm(sim.t_s).result == 0  # MAV_RESULT_ACCEPTED
        ap.commander.takeoff(sim.t_s, 2.0)
        truth, est = [], []
        for i in range(round((8.0 + hold_s) * 100)):
            sim.step_for(0.01)
            ap.tick()
            if i >= 800 and i % 10 == 0:
                truth.append(ap.truth_snapshot.position_m[:2])
                est.append(ap.snapshot.position_m[:2])
        assert ap.commander.mode is Px4Mode.AUTO_LOITER and not ap.snapshot.landed
    return np.array(truth), np.array(est)


@pytest.mark.parametrize(("preset", "lo_m", "hi_m"), [("ideal", 0.0, 0.005), ("px4", 0.005, 0.15),
                                                       ("px4_gps", 0.3, 5.0)])
def test_that_a_60_s_hold_wanders_by_the_estimates_error(preset: str, lo_m: float, hi_m: float) -> None:
    truth, est = _hold(preset, 60.0, seed=1)
    wander = np.linalg.norm(truth - truth[0], axis=1)
    rms = math.sqrt(float(np.mean(wander**2)))
    assert lo_m <= rms <= hi_m, f"{preset}: true position wandered {rms:.3f} m RMS over 60 s"
    if preset == "ideal":
        return
    # The autopilot holds its estimate: what wanders is the truth, by the change of the estimate's error.
    est_rms = math.sqrt(float(np.mean(np.linalg.norm(est - est[0], axis=1) ** 2)))
    err = truth - est
    err_rms = math.sqrt(float(np.mean(np.linalg.norm(err - err[0], axis=1) ** 2)))
    assert est_rms < 0.8 * rms
    assert 0.6 * rms < err_rms < 1.5 * rms


def test_that_the_setpoint_and_estimator_streams_report_the_flight_stack_at_px4s_onboard_rates() -> None:
    cfg = SimConfig(realism=RealismConfig(preset="px4"), payload={"enabled": False})  # type: ignore[arg-type]
    with px4_simulation(cfg, 0, egl=False) as sim:
        ap = Autopilot(sim)
        ap.tick()
        ap.commander.arm(sim.t_s)
        ap.commander.takeoff(sim.t_s, 2.0)
        counts: dict[str, int] = {}
        last: dict[str, object] = {}
        thrust_at_target: list[tuple[float, float]] = []
        for i in range(600):  # 6 s at the autopilot's 100 Hz
            sim.step_for(0.01)
            ap.tick()
            for out in ap.drain():
                name = out.msg.get_type()
                counts[name] = counts.get(name, 0) + 1
                last[name] = out.msg
                if name == "ATTITUDE_TARGET" and i > 100:
                    thrust_at_target.append((float(out.msg.thrust), float(sim.flight.thrust_norm)))
    assert counts["ATTITUDE_TARGET"] == pytest.approx(60, abs=2)  # 10 Hz
    assert counts["POSITION_TARGET_LOCAL_NED"] == pytest.approx(60, abs=2)  # 10 Hz
    assert counts["ESTIMATOR_STATUS"] == pytest.approx(6, abs=1)  # 1 Hz
    assert counts["VFR_HUD"] == pytest.approx(60, abs=2)
    # thrust is the flight stack's commanded collective thrust (issue 25's thrust model reads it)
    assert all(a == pytest.approx(b, abs=1e-6) for a, b in thrust_at_target) and thrust_at_target
    pt = last["POSITION_TARGET_LOCAL_NED"]
    assert pt.coordinate_frame == 1 and pt.z == pytest.approx(-2.0, abs=0.1)  # take-off target, boot-relative NED
    st = last["ESTIMATOR_STATUS"]
    assert st.flags & 16 and 0.0 < st.pos_horiz_accuracy < 0.2 and st.pos_horiz_ratio < 1.0
