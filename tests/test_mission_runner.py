"""The sans-IO mission core driven by hand: preflight rules, take-off sequence, failsafe and aborts.

The runner gets explicit observations and vehicle time; the real MPC (PANOC) and force controller run.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gcs.autopilot import FlightMode
from gcs.mission import load_mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.build import mpc_config
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation, PreflightReport
from gcs.planner.runner import PHASE_HANDLERS, MissionRunner

ROOT = Path(__file__).resolve().parents[1]
GOOD = {"COM_OF_LOSS_T": 1.0, "MPC_THR_HOVER": 0.5}  # as the IO layer reads them: PX4 names
EXT = FlightMode.EXTERNAL


@pytest.fixture(name="mission", scope="module")
def fixture_mission():  # type: ignore[no-untyped-def]
    return load_mission(ROOT / "tests" / "data" / "missions" / "e2e_short.yaml")


@pytest.fixture(name="mpc", scope="module")
def fixture_mpc(mission):  # type: ignore[no-untyped-def]
    return TrajectoryMpc(mpc_config(mission))


def _obs(t: float, pos=(0.0, 0.0, 0.07), vel=(0.0, 0.0, 0.0), mode: FlightMode = FlightMode.UNKNOWN, armed: bool = False,
         **kw: object) -> Observation:
    return Observation(t_s=t, position_m=pos, velocity_m_s=vel, q_wxyz=(1.0, 0.0, 0.0, 0.0), yaw_rad=0.0,
                       mode=mode, armed=armed, gripper_state=0, **kw)  # type: ignore[arg-type]


def _airborne(mission, mpc) -> MissionRunner:  # type: ignore[no-untyped-def]
    r = MissionRunner(mission, mpc=mpc)
    r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
    r.step(_obs(0.0))
    r.step(_obs(1.0, mode=EXT, armed=True, pos=(0.0, 0.0, 1.2)))
    assert r.phase is Phase.APPROACH
    return r


class TestPhaseHandlers:
    def test_that_every_non_terminal_phase_has_a_handler_and_terminal_ones_none(self) -> None:
        terminal = {Phase.DONE, Phase.ABORTED}
        missing = [p.value for p in Phase if p not in terminal and p not in PHASE_HANDLERS]
        assert missing == [], f"phases without a handler in PHASE_HANDLERS: {missing}"
        assert not terminal & PHASE_HANDLERS.keys()

    def test_that_each_handler_is_named_after_its_phase(self) -> None:
        assert all(h.__name__ == f"tick_{p.value}" for p, h in PHASE_HANDLERS.items())


class TestMissionRunner:
    @pytest.mark.parametrize(("report", "words"), [
        (PreflightReport(True, {"COM_OF_LOSS_T": 5.0, "MPC_THR_HOVER": 0.5}, 0, True), "COM_OF_LOSS_T = 5 s"),
        (PreflightReport(True, {"MPC_THR_HOVER": 0.5}, 0, True), "cannot read COM_OF_LOSS_T"),
        (PreflightReport(True, GOOD, 2, True), "gripper must report OPEN"),
        (PreflightReport(True, GOOD, -1, True, gripper="gripper (component 158)"),
         "gripper (component 158) is silent (no UG_GRIPPER_STATUS): take-off refused"),
        (PreflightReport(True, GOOD, 0, False), "camera stream delivered no frame"),
        (PreflightReport(False, GOOD, 0, True), "no heartbeat"),
    ])
    def test_that_preflight_refuses_an_unsafe_vehicle(self, mission, mpc, report, words) -> None:  # type: ignore[no-untyped-def]
        r = MissionRunner(mission, mpc=mpc)
        r.preflight(report, 0.2)
        assert r.phase is Phase.ABORTED and r.done
        assert words in r.fsm.abort_reason
        assert r.step(_obs(0.3)) == []

    def test_that_takeoff_streams_then_requests_external_control_then_arms_then_climbs(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = MissionRunner(mission, mpc=mpc)
        r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
        first = r.step(_obs(0.0))
        assert first == [ev.VelocitySetpoint((0.0, 0.0, 0.0), 0.0)]  # the stream precedes the mode switch
        assert ev.SetMode(EXT) not in r.step(_obs(0.4))
        assert ev.SetMode(EXT) in r.step(_obs(0.5))
        assert ev.SetMode(EXT) not in r.step(_obs(0.6))  # not repeated within 1 s
        assert ev.Arm() in r.step(_obs(0.7, mode=EXT))
        climb = r.step(_obs(0.8, mode=EXT, armed=True))
        assert isinstance(climb[0], ev.VelocitySetpoint) and climb[0].velocity_m_s[2] > 0.3
        assert r.phase is Phase.TAKEOFF
        r.step(_obs(3.0, mode=EXT, armed=True, pos=(0.0, 0.0, 1.15)))
        assert r.phase is Phase.APPROACH

    def test_that_the_mpc_flies_towards_the_payload_in_world_enu(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = _airborne(mission, mpc)
        cmd = r.step(_obs(1.1, mode=EXT, armed=True, pos=(0.0, 0.0, 1.2)))[0]
        assert isinstance(cmd, ev.VelocitySetpoint)
        tx, ty, _ = mission.payload.position_m
        v = cmd.velocity_m_s
        assert (v[0] * tx + v[1] * ty) / math.hypot(tx, ty) > 0.05  # heading for the payload
        assert r.stats.mpc_solve_s

    def test_that_leaving_external_control_is_a_failsafe_the_gcs_yields_to(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = _airborne(mission, mpc)
        out = r.step(_obs(1.1, mode=FlightMode.HOLD, armed=True, pos=(0.0, 0.0, 1.2)))
        assert r.phase is Phase.ABORTED and "left external control for HOLD" in r.fsm.abort_reason
        assert r.fsm.abort_kind == "autopilot_failsafe"
        assert out == []  # no LAND, no mode request: the autopilot flies now
        assert r.step(_obs(3.8, mode=FlightMode.HOLD, armed=True, pos=(0.0, 0.0, 1.2))) == []

    def test_that_a_disarm_in_the_air_is_a_failsafe(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = _airborne(mission, mpc)
        r.step(_obs(1.1, mode=EXT, armed=False, pos=(0.0, 0.0, 1.2)))
        assert r.fsm.abort_reason == "autopilot failsafe: left external control for DISARMED"
        assert r.phase is Phase.ABORTED  # already on the ground: abort_land saw it disarmed at once

    def test_that_link_loss_ends_the_mission_without_commands(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = _airborne(mission, mpc)
        r.handle(ev.LinkLost(2.0, 3.0))
        assert r.phase is Phase.ABORTED and r.fsm.abort_reason.startswith("link lost")
        assert r.step(_obs(2.1, mode=EXT, armed=True)) == []
        r.handle(ev.OperatorAbort(2.2))  # after the end nothing changes
        assert r.fsm.abort_reason.startswith("link lost")

    def test_that_an_unseen_payload_is_searched_from_a_stand_off_then_abandoned(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = _airborne(mission, mpc)
        r.step(_obs(1.1, mode=EXT, armed=True, pos=(0.0, 0.0, 1.2)))
        assert r.guidance.legs.standoff is not None
        sx, sy = r.guidance.legs.standoff
        px, py, _ = mission.payload.position_m
        assert 1.0 <= math.dist((sx, sy), (px, py)) <= 4.0
        t = 2.0
        limit = mission.timeouts.search_s + mission.timeouts.search_budget_s
        while r.phase is Phase.APPROACH and t < limit + 10.0:
            r.step(_obs(t, mode=EXT, armed=True, pos=(sx, sy, 1.2)))
            t += 0.5
        # issue 25: then a search of the disc the uncertainty leaves open (this vehicle never moves to its
        # next stand-off, so the budget ends it), and an abort that says what was searched
        assert r.phase is Phase.ABORT_LAND
        assert "payload not seen: searched a 0.50 m disc" in r.fsm.abort_reason
        assert "ended by the budget" in r.fsm.abort_reason
        assert t - 2.0 == pytest.approx(limit, abs=1.5)
