"""The look hover before the final descent: a camera that has seen the payload must see it again there
(`gcs/planner/phases/look_hover.py` saw_payload); a tipped payload that rolled away is never grasped blind."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any, cast

from gcs.planner import events as ev
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.phases.look_hover import saw_payload


def _runner(last_accept_t_s: float | None, hover_t_s: float | None, arrived_t_s: float = 40.0) -> Any:
    tracker = SimpleNamespace(last_accept_t_s=last_accept_t_s)
    return cast(Any, SimpleNamespace(perception=SimpleNamespace(tracker=tracker), hover_t_s=hover_t_s,
                                     look=[9.8, -3.0, arrived_t_s]))


def test_that_a_fix_during_the_look_counts_and_one_from_before_it_does_not() -> None:
    assert saw_payload(_runner(last_accept_t_s=41.0, hover_t_s=39.0))  # seen while looking
    assert not saw_payload(_runner(last_accept_t_s=30.0, hover_t_s=39.0))  # only on the way in: moved
    assert not saw_payload(_runner(last_accept_t_s=30.0, hover_t_s=None))


def test_that_a_look_that_cannot_tell_never_vetoes_the_descent() -> None:
    assert saw_payload(_runner(last_accept_t_s=None, hover_t_s=39.0))  # no working camera: the prior is used
    # never at the look point (gusts held it 0.8 m off, campaign seed 5): not looking from where it should
    assert saw_payload(_runner(last_accept_t_s=30.0, hover_t_s=39.0, arrived_t_s=math.nan))


def test_that_the_payload_gone_from_the_look_point_aborts_to_a_landing() -> None:
    fsm = MissionFsm("m")
    for e in (ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.FunnelEntered(20.0),
              ev.TargetLost(28.0, "payload not seen from the look point before the final descent (moved or gone)")):
        fsm.handle(e)
    assert fsm.phase is Phase.ABORT_LAND and "look point" in (fsm.abort_reason or "")
