"""Contact lost before CLOSE (gcs/planner/phases/grasp.py `_contact_lost`; the
stalled descent before it: gcs/planner/phases/descend.py `descent_stalled`): the membrane is not on the
payload (slid off its edge, or the hull sits on it), so the mission climbs back and descends again
instead of pressing on nothing until the contact timeout."""

from __future__ import annotations

from gcs.force import ForceControlConfig, ForceController
from gcs.planner import events as ev
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.phase_state import GraspAttempt
from gcs.planner.phases.grasp import _CONTACT_LOST_S, _contact_lost


def test_that_a_load_cell_unloaded_for_the_limit_is_a_lost_contact_and_a_load_resets_it() -> None:
    fc, grasp = ForceController(ForceControlConfig()), GraspAttempt()
    fc.reset(0.0)
    assert not _contact_lost(fc, grasp, 1.0)  # no sample yet: nothing to judge
    fc.filter.update(1.0, 0.0)  # unloaded
    assert not _contact_lost(fc, grasp, 10.0)
    assert not _contact_lost(fc, grasp, 10.0 + _CONTACT_LOST_S - 0.01)
    for k in range(20):  # loaded again (a bounce after the impact): the clock starts over
        fc.filter.update(11.0 + 0.01 * k, 2.0)
    assert not _contact_lost(fc, grasp, 11.2) and grasp.unloaded_since is None
    for k in range(50):
        fc.filter.update(11.3 + 0.01 * k, 0.0)
    assert not _contact_lost(fc, grasp, 12.0)
    assert _contact_lost(fc, grasp, 12.0 + _CONTACT_LOST_S)


def test_that_a_lost_contact_goes_back_to_the_approach() -> None:
    fsm = MissionFsm("m")
    for e in (ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.FunnelEntered(20.0),
              ev.ContactDetected(24.0, 0.4, 0.08), ev.FunnelLeft(27.0)):
        fsm.handle(e)
    assert fsm.phase is Phase.APPROACH and fsm.abort_reason is None


def test_that_a_force_mode_descent_without_progress_is_a_stall_and_progress_restarts_the_clock() -> None:
    from gcs.planner.phases.descend import _DESCENT_STALL_S, _STALL_DZ_M, descent_stalled

    grasp = GraspAttempt()
    t, z = 50.0, 0.30
    for _ in range(100):  # 1 s at 0.1 m/s: descending, never a stall
        t, z = t + 0.01, z - 0.001
        assert not descent_stalled(grasp, t, z)
    # the hull on the payload's edge: 1.5 cm of sag in 1.5 s. The clock runs from the last 3 cm of
    # progress (at most 0.3 s before the stall began at 0.1 m/s)
    t0, fired = t, None
    while t < t0 + _DESCENT_STALL_S + 0.05:
        t, z = t + 0.01, z - 0.5 * _STALL_DZ_M / (100 * _DESCENT_STALL_S)
        if fired is None and descent_stalled(grasp, t, z):
            fired = t
    assert fired is not None and t0 + _DESCENT_STALL_S - 0.3 <= fired <= t0 + _DESCENT_STALL_S + 0.05
