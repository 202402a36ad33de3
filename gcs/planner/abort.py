"""Why a flight ended early: the one list of abort kinds (DESIGN.md's summary contract).

The FSM classifies the first abort event by its type, or by the kind its producer named (a phase's
`TargetLost` or `LimitExceeded`); the app names `LINK_LOST` for a link that never came up; the
summary writes the value. A `StrEnum`, so a kind compares and serialises as the
contract's string.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["ABORT_KINDS", "AbortKind"]


class AbortKind(StrEnum):
    PILOT_TAKEOVER = "pilot_takeover"          # the pilot switched to a mode the GCS did not command
    AUTOPILOT_FAILSAFE = "autopilot_failsafe"  # the autopilot's own failsafe took the vehicle
    GROUND_STATION_TAKEOVER = "ground_station_takeover"  # another GCS commanded a mode (docs/operating.md: evidence)
    LINK_LOST = "link_lost"                    # the vehicle fell silent for longer than the link time-out,
    #                                            or the link cannot carry our setpoints (a saturated radio)
    INTERNAL_ERROR = "internal_error"          # ours: an exception, bad telemetry, a dead task
    PAYLOAD_ABSENT = "payload_absent"          # the camera never saw the payload
    TARGET_LOST = "target_lost"                # the payload was seen and then lost
    GRASP_FAILED = "grasp_failed"              # the grasp did not hold after its retries
    PAYLOAD_TOO_HEAVY = "payload_too_heavy"    # weighed heavier than the vehicle can carry
    PAYLOAD_UNREACHABLE = "payload_unreachable"  # closer to an obstacle than the hull allows
    TIMEOUT = "timeout"                        # a phase ran out of time
    OPERATOR = "operator"                      # the operator pressed ABORT/LAND (live view, Ctrl-C)
    PREFLIGHT = "preflight"                    # preflight refused to fly
    GRIPPER_LOST = "gripper_lost"              # the gripper component fell silent in flight (its own watch)
    COLLISION = "collision"                    # the simulator's judge saw the vehicle touch an obstacle: never a
    #                                            success, whatever was delivered (simulator only)
    LOCKSTEP_STALLED = "lockstep_stalled"      # lockstep: vehicle time stopped advancing (a wait that never ended)


ABORT_KINDS: tuple[str, ...] = tuple(k.value for k in AbortKind)
