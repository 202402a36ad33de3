"""The planner FSM: the nominal chain, the retry, every abort path, and illegal events."""

from __future__ import annotations

import pytest

from gcs.mission import MissionStateError
from gcs.planner import events as ev
from gcs.planner.fsm import TRANSITIONS, MissionFsm, Phase

NOMINAL = [
    ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.TargetLocked(9.0, (1.0, 2.0, 0.1)),
    ev.FunnelEntered(20.0), ev.ContactDetected(24.0, 0.4, 0.08), ev.ForceSteady(26.0, 2.0),
    ev.Jammed(31.0, 0.0), ev.GraspConfirmed(34.0, 0.2), ev.AtDropoff(50.0), ev.Released(53.0),
    ev.AtHome(80.0), ev.Landed(90.0, 0.1),
]


class TestMissionFsm:
    def test_that_the_nominal_chain_visits_every_phase_in_order(self) -> None:
        fsm = MissionFsm("m")
        for e in NOMINAL:
            fsm.handle(e)
        assert fsm.phase is Phase.DONE and fsm.terminal and fsm.abort_reason is None
        names = [p["name"] for p in fsm.phases(95.0)]
        assert names == ["preflight", "takeoff", "approach", "descend", "contact", "close", "lift",
                         "transit", "release", "return", "land", "done"]
        # self-transitions (TargetLocked in approach) are not phases; times come from the events
        assert fsm.phases(95.0)[2] == {"name": "approach", "t_start_s": 5.0, "t_end_s": 20.0}
        assert fsm.phases(95.0)[-1] == {"name": "done", "t_start_s": 90.0, "t_end_s": 95.0}

    def test_that_a_failed_weighing_retries_once_then_aborts(self) -> None:
        fsm = MissionFsm("m")
        for e in NOMINAL[:7]:
            fsm.handle(e)
        assert fsm.handle(ev.GraspRetry(34.0, 0.0, 1)) is Phase.APPROACH
        for e in (ev.FunnelEntered(40.0), ev.ContactDetected(41.0, 0.4, 0.1), ev.ForceSteady(43.0, 2.0),
                  ev.Jammed(48.0, 0.0)):
            fsm.handle(e)
        assert fsm.handle(ev.GraspFailed(51.0, 0.01, 2)) is Phase.ABORT_LAND
        assert fsm.abort_reason == "grasp failed: weighed 0.010 kg after attempt 2"
        assert fsm.handle(ev.Landed(60.0, 0.2)) is Phase.ABORTED

    @pytest.mark.parametrize(("event", "target", "reason"), [
        (ev.LinkLost(30.0, 3.2), Phase.ABORTED, "link lost: nothing from the vehicle for 3.2 s"),
        (ev.CommandRejected(30.0, "SetMode(EXTERNAL)", "TEMPORARILY_REJECTED"), Phase.ABORT_LAND,
         "command rejected: SetMode(EXTERNAL) (TEMPORARILY_REJECTED)"),
        (ev.FailsafeEngaged(30.0, "HOLD"), Phase.ABORTED, "autopilot failsafe: left external control for HOLD"),
        (ev.PilotTakeover(30.0, "POSITION"), Phase.ABORTED,
         "pilot takeover: the pilot switched to POSITION; the GCS stopped commanding"),
        (ev.InternalError(30.0, "stale position"), Phase.ABORT_LAND, "internal error: stale position"),
        (ev.PhaseTimeout(30.0, "approach", 180.0), Phase.ABORT_LAND, "timeout: approach took longer than 180.0 s"),
        (ev.TargetLost(30.0, "no detection for 8.0 s"), Phase.ABORT_LAND, "target lost: no detection for 8.0 s"),
        (ev.OperatorAbort(30.0), Phase.ABORT_LAND, "operator abort"),
    ])
    def test_that_each_abort_reaches_a_safe_state_with_a_reason(self, event: ev.Event, target: Phase,
                                                                 reason: str) -> None:
        fsm = MissionFsm("m")
        for e in NOMINAL[:3]:
            fsm.handle(e)
        assert fsm.handle(event) is target
        assert fsm.abort_reason == reason

    def test_that_the_first_abort_reason_is_kept(self) -> None:
        fsm = MissionFsm("m")
        fsm.handle(ev.PreflightPassed(0.0))
        fsm.handle(ev.OperatorAbort(3.0, "Ctrl-C"))
        fsm.handle(ev.LinkLost(4.0, 5.0))
        assert fsm.phase is Phase.ABORTED and fsm.abort_reason == "Ctrl-C"

    def test_that_an_illegal_event_names_event_state_and_mission(self) -> None:
        fsm = MissionFsm("parking_garage")
        with pytest.raises(MissionStateError, match="'parking_garage': event Jammed is not allowed in state "
                                                    "preflight") as info:
            fsm.handle(ev.Jammed(1.0, 0.0))
        assert (info.value.event, info.value.state) == ("Jammed", "preflight")
        assert fsm.phase is Phase.PREFLIGHT and not fsm.transitions

    def test_that_terminal_phases_accept_nothing(self) -> None:
        terminal = {Phase.DONE, Phase.ABORTED}
        assert not [k for k in TRANSITIONS if k[0] in terminal]
        fsm = MissionFsm("m")
        fsm.handle(ev.PreflightFailed(0.5, "COM_OF_LOSS_T = 5.0 s > 1.0 s"))
        with pytest.raises(MissionStateError):
            fsm.handle(ev.OperatorAbort(1.0))

    def test_that_every_airborne_phase_can_abort(self) -> None:
        airborne = {p for p in Phase} - {Phase.PREFLIGHT, Phase.DONE, Phase.ABORTED, Phase.ABORT_LAND}
        for p in airborne:
            for e in (ev.LinkLost, ev.OperatorAbort, ev.PhaseTimeout, ev.CommandRejected, ev.FailsafeEngaged,
                      ev.PilotTakeover, ev.InternalError):
                assert (p, e) in TRANSITIONS, (p, e)

    def test_that_every_transition_is_recorded_with_vehicle_time(self) -> None:
        fsm = MissionFsm("m", t_start_s=0.25)
        for e in NOMINAL:
            fsm.handle(e)
        assert [t.t_s for t in fsm.transitions] == [e.t_s for e in NOMINAL if not isinstance(e, ev.TargetLocked)]
        assert fsm.transitions[0].source is Phase.PREFLIGHT and fsm.transitions[0].event == "PreflightPassed"
