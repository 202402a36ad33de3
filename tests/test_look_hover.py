"""The look hover before the final descent: a camera that has seen the payload must see it again there
(`gcs/planner/phases/look_hover.py` saw_payload); a tipped payload that rolled away is never grasped blind."""

from __future__ import annotations

import math

from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.phase_state import DescentState, LookPoint
from gcs.planner.phases.look_hover import saw_payload


def _descent(hover_t_s: float | None, arrived_t_s: float = 40.0) -> DescentState:
    return DescentState(hover_t_s=hover_t_s, look=LookPoint(9.8, -3.0, arrived_t_s))


def test_that_a_fix_during_the_look_counts_and_one_from_before_it_does_not() -> None:
    assert saw_payload(_descent(hover_t_s=39.0), last_accept_t_s=41.0)  # seen while looking
    assert not saw_payload(_descent(hover_t_s=39.0), last_accept_t_s=30.0)  # only on the way in: moved
    assert not saw_payload(_descent(hover_t_s=None), last_accept_t_s=30.0)


def test_that_a_look_that_cannot_tell_never_vetoes_the_descent() -> None:
    assert saw_payload(_descent(hover_t_s=39.0), last_accept_t_s=None)  # no working camera: the prior is used
    # never at the look point (gusts held it 0.8 m off, campaign seed 5): not looking from where it should
    assert saw_payload(_descent(hover_t_s=39.0, arrived_t_s=math.nan), last_accept_t_s=30.0)


def test_that_the_payload_gone_from_the_look_point_aborts_to_a_landing() -> None:
    fsm = MissionFsm("m")
    for e in (ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.FunnelEntered(20.0),
              ev.TargetLost(28.0, "payload not seen from the look point before the final descent (moved or gone)",
                            AbortKind.PAYLOAD_ABSENT)):
        fsm.handle(e)
    assert fsm.phase is Phase.ABORT_LAND and "look point" in (fsm.abort_reason or "")
    assert fsm.abort_kind is AbortKind.PAYLOAD_ABSENT  # named by the producer, never read from the text
