"""Issue 13 items 1-2, sans-IO: every fault in every phase ends in the safe action; the GCS yields to the pilot.

The real runner (MPC, force controller) is driven by hand through `SafetySupervisor.tick` (one
`TickInputs` in, the `TickOutput`'s commands out); faults are
injected in the observation path (non-finite or stale streams), as a dead task, or as an exception
raised by the phase handler of the phase under test.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest

from gcs.autopilot import FlightMode
from gcs.mission import load_mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.build import mpc_config
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation, PreflightReport
from gcs.planner.runner import PHASE_HANDLERS, MissionRunner
from gcs.planner.supervisor import InputCheck, SafetySupervisor, StreamStamps
from gcs.planner.tick import TickInputs

ROOT = Path(__file__).resolve().parents[1]
GOOD = {"COM_OF_LOSS_T": 1.0, "MPC_THR_HOVER": 0.5}
EXT = FlightMode.EXTERNAL
FLOWN = [p for p in PHASE_HANDLERS if p not in (Phase.PREFLIGHT, Phase.ABORT_LAND)]


@pytest.fixture(name="mission", scope="module")
def fixture_mission():  # type: ignore[no-untyped-def]
    return load_mission(ROOT / "tests" / "data" / "missions" / "e2e_short.yaml")


@pytest.fixture(name="mpc", scope="module")
def fixture_mpc(mission):  # type: ignore[no-untyped-def]
    return TrajectoryMpc(mpc_config(mission))


def _obs(t: float, pos=(0.0, 0.0, 1.2), mode: FlightMode = EXT, armed: bool = True, **kw: object) -> Observation:
    return Observation(t_s=t, position_m=pos, velocity_m_s=(0.0, 0.0, 0.0), q_wxyz=(1.0, 0.0, 0.0, 0.0),
                       yaw_rad=0.0, mode=mode, armed=armed, gripper_state=0, force_n=0.0, force_t_s=t,
                       **kw)  # type: ignore[arg-type]


def _tick(sup: SafetySupervisor, obs: Observation, stamps: StreamStamps) -> list[ev.Command]:
    return sup.tick(TickInputs(obs, stamps)).commands


def _fresh(t: float) -> StreamStamps:
    return StreamStamps(position_t_s=t, attitude_t_s=t, force_t_s=t, camera_t_s=t)


def _in_phase(mission, mpc, phase: Phase) -> tuple[MissionRunner, SafetySupervisor]:  # type: ignore[no-untyped-def]
    r = MissionRunner(mission, mpc=mpc)
    sup = SafetySupervisor(r, InputCheck(camera=True))
    r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
    _tick(sup, _obs(0.0, mode=FlightMode.HOLD, armed=False), _fresh(0.0))
    _tick(sup, _obs(1.0, pos=(0.0, 0.0, 1.2)), _fresh(1.0))
    assert r.phase is Phase.APPROACH
    r.fsm.phase = phase  # test set-up: put the FSM in the phase under test (its handler runs next)
    r.fsm.t_phase_s = 1.0
    return r, sup


FAULTS = ["exception", "dead_task", "nan_position", "stale_position", "stale_attitude", "stale_load_cell",
          "stale_camera"]


def _inject(fault: str, sup: SafetySupervisor, t: float, monkeypatch: pytest.MonkeyPatch,
            phase: Phase) -> tuple[Observation, StreamStamps]:
    obs, st = _obs(t), _fresh(t)
    if fault == "exception":
        def boom(*_: object) -> None:
            msg = "injected solver failure"
            raise FloatingPointError(msg)
        monkeypatch.setitem(PHASE_HANDLERS, phase, boom)
    elif fault == "dead_task":
        sup.report_dead_task("camera feed", ConnectionResetError("peer gone"))
    elif fault == "nan_position":
        obs = replace(obs, position_m=(math.nan, 0.0, 1.2))
    elif fault == "stale_position":
        st = replace(st, position_t_s=t - 0.8)
    elif fault == "stale_attitude":
        st = replace(st, attitude_t_s=t - 0.8)
    elif fault == "stale_load_cell":
        st = replace(st, force_t_s=t - 0.8)
    elif fault == "stale_camera":
        sup.check.check(obs, st, phase)  # the camera is wanted from here on (in approach)
        obs, st = _obs(t + 2.0), replace(_fresh(t + 2.0), camera_t_s=t)
    return obs, st


class TestSafetySupervisor:
    @pytest.mark.parametrize("phase", FLOWN, ids=[p.value for p in FLOWN])
    @pytest.mark.parametrize("fault", FAULTS)
    def test_that_a_fault_in_any_phase_stops_setpoints_holds_then_lands(self, mission, mpc, phase: Phase,  # type: ignore[no-untyped-def]
                                                                       fault: str, monkeypatch) -> None:
        r, sup = _in_phase(mission, mpc, phase)
        if fault == "stale_camera" and phase is not Phase.APPROACH:
            obs, st = _inject(fault, sup, 2.0, monkeypatch, phase)
            _tick(sup, obs, st)
            assert r.fsm.abort_kind is None  # the camera is wanted only while approaching
            return
        obs, st = _inject(fault, sup, 2.0, monkeypatch, phase)
        first = _tick(sup, obs, st)
        kind = "gripper_lost" if fault == "stale_load_cell" else "internal_error"  # the gripper's own silence
        assert r.fsm.abort_kind == kind, r.fsm.abort_reason
        assert r.fsm.abort_reason is not None and r.fsm.abort_reason.startswith(kind.replace("_", " ") + ": ")
        assert not [c for c in first if isinstance(c, ev.VelocitySetpoint | ev.AttitudeThrustSetpoint)]
        assert ev.Hold() in first or (kind == "gripper_lost" and ev.Land() in first)  # a healthy vehicle lands
        monkeypatch.undo()
        later: list[ev.Command] = []
        for k in range(1, 40):
            t = 4.0 + 0.1 * k
            later += _tick(sup, _obs(t, mode=FlightMode.HOLD), _fresh(t))
        assert not [c for c in later if isinstance(c, ev.VelocitySetpoint | ev.AttitudeThrustSetpoint | ev.Arm)]
        assert ev.Land() in first + later  # after the hold, over free ground
        _tick(sup, _obs(9.0, mode=FlightMode.LAND, armed=False, pos=(0.0, 0.0, 0.07)), _fresh(7.0))
        assert r.phase is Phase.ABORTED and r.fsm.abort_kind == kind

    def test_that_a_fault_in_preflight_ends_the_mission_without_a_command(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = MissionRunner(mission, mpc=mpc)
        sup = SafetySupervisor(r)
        out = _tick(sup, _obs(0.5, mode=FlightMode.HOLD, armed=False), replace(_fresh(0.5), position_t_s=-0.5))
        assert out == []
        assert r.phase is Phase.ABORTED and r.fsm.abort_kind == "internal_error"

    def test_that_a_runner_that_cannot_even_abort_gets_the_supervisors_own_fallback(self, mission, mpc,  # type: ignore[no-untyped-def]
                                                                                    monkeypatch) -> None:
        r, sup = _in_phase(mission, mpc, Phase.APPROACH)

        def boom(*_: object) -> None:
            msg = "broken core"
            raise RuntimeError(msg)
        monkeypatch.setattr(MissionRunner, "step", boom)
        assert _tick(sup, _obs(2.0), _fresh(2.0)) == [ev.Hold()]
        assert _tick(sup, _obs(3.0, mode=FlightMode.HOLD), _fresh(3.0)) == []
        assert _tick(sup, _obs(4.1, mode=FlightMode.HOLD), _fresh(4.1)) == [ev.Land()]
        assert sup.fallback_done and "RuntimeError in phase approach: broken core" in (sup.fault or "")

    def test_that_no_landing_is_commanded_above_an_obstacle(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r, sup = _in_phase(mission, mpc, Phase.TRANSIT)
        crate = mission.obstacles[0].center_m
        pos = (crate[0], crate[1], 2.0)
        out = _tick(sup, replace(_obs(2.0, pos=pos), position_m=(math.nan, 0.0, 2.0)), _fresh(2.0))
        assert ev.Hold() in out
        for k in range(1, 60):
            t = 2.0 + 0.1 * k
            assert ev.Land() not in _tick(sup, _obs(t, pos=pos, mode=FlightMode.HOLD), _fresh(t))


class TestYieldToThePilot:
    @pytest.mark.parametrize("mode", [FlightMode.POSITION, FlightMode.MANUAL, FlightMode.ALTITUDE])
    @pytest.mark.parametrize("phase", [Phase.APPROACH, Phase.CONTACT, Phase.TRANSIT, Phase.LAND])
    def test_that_a_pilot_mode_ends_control_at_once(self, mission, mpc, phase: Phase, mode: FlightMode) -> None:  # type: ignore[no-untyped-def]
        r, sup = _in_phase(mission, mpc, phase)
        out = _tick(sup, _obs(2.0, mode=mode), _fresh(2.0))
        assert out == []
        assert r.phase is Phase.ABORTED and r.fsm.abort_kind == "pilot_takeover"
        for k in range(1, 30):  # nothing afterwards: no LAND spam, no mode request, no re-arm
            t = 2.0 + 0.2 * k
            assert _tick(sup, _obs(t, mode=mode, armed=k % 2 == 0), _fresh(t)) == []

    def test_that_a_takeover_during_take_off_is_yielded_to(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = MissionRunner(mission, mpc=mpc)
        sup = SafetySupervisor(r)
        r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
        _tick(sup, _obs(0.0, mode=FlightMode.HOLD, armed=False, pos=(0, 0, 0.07)), _fresh(0.0))
        assert ev.SetMode(EXT) in _tick(sup, _obs(0.6, mode=FlightMode.HOLD, armed=False, pos=(0, 0, 0.07)), _fresh(0.6))
        assert ev.Arm() in _tick(sup, _obs(0.8, armed=False, pos=(0, 0, 0.07)), _fresh(0.8))
        _tick(sup, _obs(1.0, pos=(0, 0, 0.3)), _fresh(1.0))
        assert r.phase is Phase.TAKEOFF
        assert _tick(sup, _obs(1.2, mode=FlightMode.POSITION, pos=(0, 0, 0.4)), _fresh(1.2)) == []
        assert r.fsm.abort_kind == "pilot_takeover"
        assert _tick(sup, _obs(2.5, mode=FlightMode.POSITION, armed=False), _fresh(2.5)) == []  # no re-arm

    def test_that_a_disarm_during_take_off_is_never_re_armed(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r = MissionRunner(mission, mpc=mpc)
        sup = SafetySupervisor(r)
        r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
        _tick(sup, _obs(0.0, mode=FlightMode.HOLD, armed=False), _fresh(0.0))
        _tick(sup, _obs(0.6, mode=FlightMode.HOLD, armed=False), _fresh(0.6))
        _tick(sup, _obs(0.8, armed=False), _fresh(0.8))
        _tick(sup, _obs(1.0, pos=(0, 0, 0.3)), _fresh(1.0))
        out = _tick(sup, _obs(1.2, armed=False, pos=(0, 0, 0.1)), _fresh(1.2))
        assert ev.Arm() not in out and r.done and r.fsm.abort_kind == "autopilot_failsafe"

    def test_that_commanded_modes_are_not_a_takeover(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r, sup = _in_phase(mission, mpc, Phase.APPROACH)
        r.handle(ev.TargetLost(2.0, "no detection"))  # an abort that lands: LAND is then ours
        assert ev.Land() in _tick(sup, _obs(2.1), _fresh(2.1))
        _tick(sup, _obs(2.2, mode=FlightMode.LAND), _fresh(2.2))
        assert r.phase is Phase.ABORT_LAND
        _tick(sup, _obs(2.4, mode=FlightMode.RETURN), _fresh(2.4))  # but the autopilot's RTL is not
        assert r.phase is Phase.ABORTED and r.fsm.abort_reason == "target lost: no detection"


class TestSummaryKinds:
    def test_that_a_summary_says_what_ended_the_run_and_where_its_metrics_come_from(self) -> None:
        from gcs.flightlog.summary import RunStats, make_summary

        s = make_summary(RunStats(), phases=[], finished=False, aborted_reason="pilot takeover: POSITION",
                         log_dir=None, abort_kind=AbortKind.PILOT_TAKEOVER)
        assert s["abort_kind"] == "pilot_takeover" and s["metrics_source"] == "vehicle_estimate"
        assert s["collisions"] is None  # a real vehicle cannot know it: null, never 0
        truth = RunStats(collisions=0)
        s = make_summary(truth, phases=[], finished=True, aborted_reason=None, log_dir=None,
                         metrics_source="simulator_truth")
        assert s["abort_kind"] is None and s["collisions"] == 0 and s["metrics_source"] == "simulator_truth"

    def test_that_touching_an_obstacle_is_never_a_success(self) -> None:
        """Issue 27: a delivered run whose judge saw a contact is a failure of its own kind."""
        from gcs.flightlog.summary import RunStats, make_summary

        st = RunStats(collisions=2, min_clearance_m=0.0002, released_xy_m=(1.0, 0.0), payload_final_xy_m=(1.0, 0.0),
                      dropoff_xy_m=(1.0, 0.0), dropoff_radius_m=0.5)
        s = make_summary(st, phases=[], finished=True, aborted_reason=None, log_dir=None,
                         metrics_source="simulator_truth")
        assert s["delivered"] is True and s["success"] is False
        assert s["abort_kind"] == "collision"
        assert "2 contacts" in s["aborted_reason"] and "0.000 m" in s["aborted_reason"]
        # an abort that also touched keeps its own kind (the first cause), and is no success either
        s = make_summary(st, phases=[], finished=False, aborted_reason="timeout: descend", log_dir=None,
                         abort_kind=AbortKind.TIMEOUT, metrics_source="simulator_truth")
        assert s["abort_kind"] == "timeout" and s["success"] is False
