"""The mission planner's state machine (paper Fig. 1 and Fig. 3) as one transition table.

Theory of operation
-------------------
Rule 1: the table `TRANSITIONS` below is the whole behaviour. A (phase, event type) pair that is not
        in it is illegal and raises `MissionStateError` naming the event, the phase and the mission;
        nothing is silently ignored.
Rule 2: the nominal chain is preflight -> takeoff -> approach -> descend -> contact -> close -> lift
        -> transit -> release -> return -> land -> done. Only `lift` branches: GraspRetry goes back to
        approach (the lift handler reopens the membrane first), GraspFailed aborts.
        The dry run (`--no-grasp`, `phases/dry_run.py`) skips the grasp and the release: preflight ->
        takeoff -> approach -(DryRunLooked)-> transit -(DryRunOverDropoff)-> return -> land -> done.
        Only the dry run's handlers fire those two events.
Rule 3: every airborne phase accepts the abort events. LinkLost ends in `aborted` at once (nothing
        can be commanded; the autopilot's own offboard-loss failsafe flies), and so do PilotTakeover
        and FailsafeEngaged (the GCS yields: someone else flies now, DESIGN.md); every other abort
        goes to `abort_land` (LinkSaturated too: a saturated link carries commands again once the
        setpoints stop), where the runner commands a landing (InternalError: hold first), and
        ends in `aborted` once landed. `abort_kind` (an `AbortKind`, the summary contract's) classifies
        the first abort: by the event's type, or the kind its producer named (`abort_kind()`).
Rule 4: `done` and `aborted` are terminal: they accept nothing. The first abort's reason is kept.
Rule 5: every transition is recorded with its vehicle time; `phases()` turns that record into the
        summary's `phases` list.
The FSM is sans-IO: it never looks at a clock; times come in with the events.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum

from gcs.mission.errors import MissionStateError
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind

__all__ = ["TRANSITIONS", "MissionFsm", "Phase", "Transition", "abort_kind", "abort_reason"]

log = logging.getLogger(__name__)


class Phase(str, Enum):
    PREFLIGHT = "preflight"
    TAKEOFF = "takeoff"
    APPROACH = "approach"
    DESCEND = "descend"
    CONTACT = "contact"
    CLOSE = "close"
    LIFT = "lift"
    TRANSIT = "transit"
    RELEASE = "release"
    RETURN = "return"
    LAND = "land"
    DONE = "done"
    ABORT_LAND = "abort_land"
    ABORTED = "aborted"


P = Phase
_AIRBORNE = (P.TAKEOFF, P.APPROACH, P.DESCEND, P.CONTACT, P.CLOSE, P.LIFT, P.TRANSIT, P.RELEASE,
             P.RETURN, P.LAND)
_ABORTS_TO_LAND = (ev.CommandRejected, ev.InternalError, ev.PhaseTimeout, ev.OperatorAbort, ev.LimitExceeded,
                   ev.LinkSaturated, ev.ClockStalled)
_YIELDS = (ev.LinkLost, ev.PilotTakeover, ev.GroundStationTakeover, ev.FailsafeEngaged)  # someone else flies: end our control at once

TRANSITIONS: dict[tuple[Phase, type[ev.Event]], Phase] = {
    # Rule 2: the nominal chain
    (P.PREFLIGHT, ev.PreflightPassed): P.TAKEOFF,
    (P.PREFLIGHT, ev.PreflightFailed): P.ABORTED,
    (P.PREFLIGHT, ev.LinkLost): P.ABORTED,
    (P.PREFLIGHT, ev.LinkSaturated): P.ABORTED,
    (P.PREFLIGHT, ev.OperatorAbort): P.ABORTED,
    (P.PREFLIGHT, ev.PhaseTimeout): P.ABORTED,
    (P.PREFLIGHT, ev.InternalError): P.ABORTED,
    (P.PREFLIGHT, ev.ClockStalled): P.ABORTED,
    (P.PREFLIGHT, ev.PilotTakeover): P.ABORTED,
    (P.PREFLIGHT, ev.FailsafeEngaged): P.ABORTED,
    (P.PREFLIGHT, ev.GroundStationTakeover): P.ABORTED,
    (P.TAKEOFF, ev.TakeoffReached): P.APPROACH,
    (P.APPROACH, ev.TargetLocked): P.APPROACH,
    (P.APPROACH, ev.FunnelEntered): P.DESCEND,
    (P.APPROACH, ev.ContactDetected): P.CONTACT,
    (P.APPROACH, ev.TargetLost): P.ABORT_LAND,
    (P.DESCEND, ev.TargetLocked): P.DESCEND,
    (P.DESCEND, ev.FunnelLeft): P.APPROACH,
    (P.DESCEND, ev.ContactDetected): P.CONTACT,
    (P.DESCEND, ev.TargetLost): P.ABORT_LAND,
    (P.CONTACT, ev.ForceSteady): P.CLOSE,
    (P.CONTACT, ev.FunnelLeft): P.APPROACH,
    (P.CLOSE, ev.Jammed): P.LIFT,
    (P.LIFT, ev.GraspConfirmed): P.TRANSIT,
    (P.LIFT, ev.GraspRetry): P.APPROACH,
    (P.LIFT, ev.GraspFailed): P.ABORT_LAND,
    (P.TRANSIT, ev.AtDropoff): P.RELEASE,
    # Rule 2, the dry run: no descent, no release
    (P.APPROACH, ev.DryRunLooked): P.TRANSIT,
    (P.TRANSIT, ev.DryRunOverDropoff): P.RETURN,
    (P.RELEASE, ev.Released): P.RETURN,
    (P.RETURN, ev.AtHome): P.LAND,
    (P.LAND, ev.Landed): P.DONE,
    # Rule 3: aborts
    **{(s, e): P.ABORTED for s in (*_AIRBORNE, P.ABORT_LAND) for e in _YIELDS},
    **{(s, e): P.ABORT_LAND for s in _AIRBORNE for e in _ABORTS_TO_LAND},
    (P.ABORT_LAND, ev.Landed): P.ABORTED,
    (P.ABORT_LAND, ev.PhaseTimeout): P.ABORTED,
    (P.ABORT_LAND, ev.OperatorAbort): P.ABORT_LAND,
    (P.ABORT_LAND, ev.CommandRejected): P.ABORT_LAND,
    (P.ABORT_LAND, ev.InternalError): P.ABORT_LAND,
    (P.ABORT_LAND, ev.LinkSaturated): P.ABORT_LAND,
    (P.ABORT_LAND, ev.ClockStalled): P.ABORT_LAND,
}

_REASON_EVENTS = (ev.PreflightFailed, ev.LinkLost, ev.LinkSaturated, ev.CommandRejected, ev.FailsafeEngaged, ev.PhaseTimeout,
                  ev.OperatorAbort, ev.TargetLost, ev.GraspFailed, ev.PilotTakeover, ev.GroundStationTakeover,
                  ev.InternalError, ev.LimitExceeded, ev.ClockStalled)


def abort_kind(event: ev.Event) -> AbortKind:
    """The summary's `abort_kind` (DESIGN.md summary contract) for the first abort event: from the
    event's type, or the kind its producer named (`TargetLost`, `LimitExceeded`)."""
    match event:
        case ev.PreflightFailed():
            return AbortKind.PREFLIGHT
        case ev.LinkLost() | ev.LinkSaturated():
            return AbortKind.LINK_LOST
        case ev.PilotTakeover():
            return AbortKind.PILOT_TAKEOVER
        case ev.GroundStationTakeover():
            return AbortKind.GROUND_STATION_TAKEOVER
        case ev.FailsafeEngaged() | ev.CommandRejected():  # the autopilot took or refused control
            return AbortKind.AUTOPILOT_FAILSAFE
        case ev.PhaseTimeout():
            return AbortKind.TIMEOUT
        case ev.OperatorAbort():
            return AbortKind.OPERATOR
        case ev.TargetLost(kind=k) | ev.LimitExceeded(kind=k):
            return k
        case ev.GraspFailed():
            return AbortKind.GRASP_FAILED
        case ev.ClockStalled():
            return AbortKind.LOCKSTEP_STALLED
    return AbortKind.INTERNAL_ERROR


def abort_reason(event: ev.Event) -> str:
    """Human-readable reason for the summary's `aborted_reason`."""
    match event:
        case ev.PreflightFailed(reason=r):
            return f"preflight failed: {r}"
        case ev.LinkLost(silent_s=s):
            return f"link lost: nothing from the vehicle for {s:.1f} s"
        case ev.LinkSaturated(reason=r):
            return r
        case ev.CommandRejected(command=c, result=r):
            return f"command rejected: {c} ({r})"
        case ev.FailsafeEngaged(mode=m, evidence=e):
            return f"autopilot failsafe: {e}" if e else f"autopilot failsafe: left external control for {m}"
        case ev.PilotTakeover(mode=m, evidence=e):
            return f"pilot takeover: {e or f'the pilot switched to {m}'}; the GCS stopped commanding"
        case ev.GroundStationTakeover(evidence=e):
            return f"ground station takeover: {e}; the GCS stopped commanding"
        case ev.InternalError(reason=r):
            return f"internal error: {r}"
        case ev.ClockStalled(reason=r):
            return f"lockstep stalled: {r}"
        case ev.PhaseTimeout(phase=p, limit_s=lim):
            return f"timeout: {p} took longer than {lim:.1f} s"
        case ev.OperatorAbort(reason=r):
            return r
        case ev.LimitExceeded(kind=k, reason=r):
            return f"{k.replace('_', ' ')}: {r}"
        case ev.TargetLost(reason=r):
            return f"target lost: {r}"
        case ev.GraspFailed(mass_kg=m, attempt=a):
            return f"grasp failed: weighed {m:.3f} kg after attempt {a}"
    return type(event).__name__


@dataclass(frozen=True, slots=True)
class Transition:
    t_s: float
    source: Phase
    target: Phase
    event: str


class MissionFsm:
    """Holds the phase; `handle(event)` applies the table (Rule 1) and records the transition."""

    def __init__(self, mission_name: str, t_start_s: float = 0.0) -> None:
        self.mission_name = mission_name
        self.phase = Phase.PREFLIGHT
        self.t_start_s = t_start_s
        self.t_phase_s = t_start_s
        self.transitions: list[Transition] = []
        self.abort_reason: str | None = None
        self.abort_kind: AbortKind | None = None  # DESIGN.md summary contract, set with abort_reason

    @property
    def terminal(self) -> bool:
        return self.phase in (Phase.DONE, Phase.ABORTED)

    def accepts(self, event_type: type[ev.Event]) -> bool:
        return (self.phase, event_type) in TRANSITIONS

    def handle(self, event: ev.Event) -> Phase:
        """Apply one event. Returns the new phase.

        Raises:
            MissionStateError: the table has no entry for (phase, type(event)).
        """
        key = (self.phase, type(event))
        if key not in TRANSITIONS:
            raise MissionStateError(self.mission_name, self.phase.value, type(event).__name__)
        target = TRANSITIONS[key]
        if isinstance(event, _REASON_EVENTS) and self.abort_reason is None and target in (
                Phase.ABORT_LAND, Phase.ABORTED):
            self.abort_reason = abort_reason(event)
            self.abort_kind = abort_kind(event)
        if target is not self.phase:
            self.transitions.append(Transition(event.t_s, self.phase, target, type(event).__name__))
            log.info("t=%.2f s %s -> %s on %s", event.t_s, self.phase.value, target.value, type(event).__name__)
            self.phase = target
            self.t_phase_s = event.t_s
        return self.phase

    def phases(self, t_end_s: float) -> list[dict[str, float | str]]:
        """The summary's phase list: one entry per visit, `{name, t_start_s, t_end_s}`."""
        out: list[dict[str, float | str]] = []
        start, name = self.t_start_s, Phase.PREFLIGHT.value
        for tr in self.transitions:
            out.append({"name": name, "t_start_s": round(start, 3), "t_end_s": round(tr.t_s, 3)})
            start, name = tr.t_s, tr.target.value
        out.append({"name": name, "t_start_s": round(start, 3), "t_end_s": round(max(t_end_s, start), 3)})
        return out
