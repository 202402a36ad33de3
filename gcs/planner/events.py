"""Planner events (what happened) and commands (what the IO layer must do).

Events drive the FSM (`fsm.py`); every event carries the vehicle time `t_s` at which the runner
observed it. Commands are what `MissionRunner.step` returns (the `Command` union); the flight's executor
(`gcs/flight/executor.py`) carries them out through the vehicle proxy, and a refused switch to
external control comes back as a `CommandRejected` event. Abort events carry their `AbortKind`
where the type alone does not say it (`TargetLost`, `LimitExceeded`).
All positions and velocities are world ENU, yaw ENU from +x counter-clockwise, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

from aerocommon.types import Vec3
from gcs.autopilot import FlightMode
from gcs.planner.abort import AbortKind

__all__ = [
    # events
    "Event", "PreflightPassed", "PreflightFailed", "TakeoffReached", "TargetLocked", "TargetLost",
    "FunnelEntered", "FunnelLeft", "ContactDetected", "ForceSteady", "Jammed", "GraspConfirmed",
    "GraspRetry", "GraspFailed", "AtDropoff", "Released", "AtHome", "Landed", "DryRunLooked", "DryRunOverDropoff",
    "LinkLost", "LinkSaturated",
    "CommandRejected", "FailsafeEngaged", "PilotTakeover", "GroundStationTakeover", "InternalError", "PhaseTimeout",
    "OperatorAbort", "LimitExceeded", "ClockStalled",
    # commands
    "Command", "Arm", "Disarm", "SetMode", "VelocitySetpoint", "AttitudeThrustSetpoint", "GripperClose",
    "GripperOpen", "GripperTare", "Land", "Hold",
]


@dataclass(frozen=True, slots=True)
class Event:
    """Base of every planner event."""

    t_s: float


@dataclass(frozen=True, slots=True)
class PreflightPassed(Event):
    """Link, parameters, gripper and camera checks all passed."""


@dataclass(frozen=True, slots=True)
class PreflightFailed(Event):
    reason: str


@dataclass(frozen=True, slots=True)
class TakeoffReached(Event):
    altitude_m: float


@dataclass(frozen=True, slots=True)
class TargetLocked(Event):
    """c_lock went to 1: the camera confirmed the payload."""

    position_m: Vec3


@dataclass(frozen=True, slots=True)
class TargetLost(Event):
    """The camera lost the payload (`TARGET_LOST`: seen, then no detection for longer than the mission's
    timeout) or does not find it (`PAYLOAD_ABSENT`: never seen, or not where it was seen last)."""

    reason: str
    kind: AbortKind = AbortKind.TARGET_LOST


@dataclass(frozen=True, slots=True)
class FunnelEntered(Event):
    """The vehicle is above the target, inside the funnel (25): final descent."""


@dataclass(frozen=True, slots=True)
class FunnelLeft(Event):
    """Pushed out of the funnel (gust, target update): climb back and re-approach."""


@dataclass(frozen=True, slots=True)
class ContactDetected(Event):
    """f_m > delta and rising (paper Remark 2): switch zeta to force control."""

    force_n: float
    speed_m_s: float


@dataclass(frozen=True, slots=True)
class ForceSteady(Event):
    """|e_f| < c_e1 and |de_f/dt| < c_e2: the gripper close command is sent."""

    force_n: float


@dataclass(frozen=True, slots=True)
class Jammed(Event):
    """The membrane reports CLOSED (beta below the closed threshold)."""

    beta: float


@dataclass(frozen=True, slots=True)
class GraspConfirmed(Event):
    mass_kg: float


@dataclass(frozen=True, slots=True)
class GraspRetry(Event):
    """The weighed mass was too small and an attempt is left: reopen and try again."""

    mass_kg: float
    attempt: int


@dataclass(frozen=True, slots=True)
class GraspFailed(Event):
    """The weighed mass was too small on the last attempt."""

    mass_kg: float
    attempt: int


@dataclass(frozen=True, slots=True)
class AtDropoff(Event):
    """Over the drop-off centre at release height."""


@dataclass(frozen=True, slots=True)
class Released(Event):
    """The membrane is open again and the load cell no longer carries the payload."""


@dataclass(frozen=True, slots=True)
class AtHome(Event):
    """Over the start position."""


@dataclass(frozen=True, slots=True)
class Landed(Event):
    """On the ground and disarmed (or landed and still)."""

    speed_m_s: float


@dataclass(frozen=True, slots=True)
class DryRunLooked(Event):
    """Dry run (`--no-grasp`): the look hover beside the payload estimate is over; `seen`: the camera
    fixed the payload from it (a dry run goes on either way)."""

    seen: bool


@dataclass(frozen=True, slots=True)
class DryRunOverDropoff(Event):
    """Dry run: hovered over the drop-off centre at cruise altitude (nothing to release)."""


@dataclass(frozen=True, slots=True)
class LinkLost(Event):
    silent_s: float


@dataclass(frozen=True, slots=True)
class LinkSaturated(Event):
    """The link still carries frames but not ours (a telemetry radio reports overruns while the GCS sends
    more than it carries, `gcs.link.radio`): stop the setpoints and land, kind `link_lost`.

    reason: names the radio, its numbers, our uplink rate and what to change.
    """

    reason: str


@dataclass(frozen=True, slots=True)
class CommandRejected(Event):
    """The vehicle refused a command (e.g. SetMode(EXTERNAL)), after the proxy's retries."""

    command: str
    result: str


@dataclass(frozen=True, slots=True)
class FailsafeEngaged(Event):
    """The autopilot left the commanded mode on its own (offboard loss, battery, ...)."""

    mode: str  # the FlightMode it went to, or "DISARMED"
    evidence: str = ""  # what the wire showed (gcs.planner.attribution), e.g. the link gap before the change


@dataclass(frozen=True, slots=True)
class PilotTakeover(Event):
    """The pilot switched the autopilot to a mode of theirs (RC takeover): the GCS yields at once."""

    mode: str  # the FlightMode the pilot selected
    evidence: str = ""  # what the wire showed: RC channels moving, the autopilot's words, or the mode alone


@dataclass(frozen=True, slots=True)
class GroundStationTakeover(Event):
    """Another ground station (QGroundControl, a second GCS) changed the mode: the GCS yields at once."""

    mode: str
    evidence: str  # the foreign command or the vehicle's ack to it


@dataclass(frozen=True, slots=True)
class InternalError(Event):
    """The GCS itself failed (exception, dead task, non-finite or stale input): hold, then land."""

    reason: str


@dataclass(frozen=True, slots=True)
class ClockStalled(Event):
    """Lockstep: vehicle time stopped (the GCS waited on something without granting time, or the
    simulator stopped answering between grants): land if airborne, kind `lockstep_stalled`.

    reason: names the wait (the awaiting code's innermost frame) and how long it lasted.
    """

    reason: str


@dataclass(frozen=True, slots=True)
class PhaseTimeout(Event):
    phase: str
    limit_s: float


@dataclass(frozen=True, slots=True)
class LimitExceeded(Event):
    """A measured value broke a limit of the airframe, a sensor or the geometry (abort to land).

    kind: the summary's abort_kind (e.g. PAYLOAD_TOO_HEAVY, GRASP_FAILED for a load-cell fault,
    PAYLOAD_UNREACHABLE, INTERNAL_ERROR for thrust saturation outside the grasp);
    reason: names the phase, the measured value and the limit.
    """

    kind: AbortKind
    reason: str


@dataclass(frozen=True, slots=True)
class OperatorAbort(Event):
    """Ctrl-C or an explicit stop request."""

    reason: str = "operator abort"


# ------------------------------------------------------------------------------------------- commands
# Each command is its own frozen dataclass and `Command` is their union (no base class), so a
# `match` over a command can be checked exhaustive (`typing.assert_never`, gcs/flight/executor.py).


@dataclass(frozen=True, slots=True)
class Arm:
    pass


@dataclass(frozen=True, slots=True)
class Disarm:
    pass


@dataclass(frozen=True, slots=True)
class SetMode:
    mode: FlightMode  # EXTERNAL, HOLD, LAND; the vehicle proxy's profile encodes it


@dataclass(frozen=True, slots=True)
class VelocitySetpoint:
    """Trajectory mode (zeta = 0): world ENU velocity and yaw rate."""

    velocity_m_s: Vec3
    yaw_rate_rad_s: float


@dataclass(frozen=True, slots=True)
class AttitudeThrustSetpoint:
    """Force mode (zeta = 1) or `control.low_level: paper`: attitude (FLU roll/pitch from the xy
    cascade, yaw_rad) and a collective thrust u_T."""

    yaw_rad: float
    thrust_n: float
    thrust_normalized: float
    roll_rad: float = 0.0
    pitch_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class GripperClose:
    pass


@dataclass(frozen=True, slots=True)
class GripperOpen:
    pass


@dataclass(frozen=True, slots=True)
class GripperTare:
    """Zero the load cell (UG_GRIPPER_ACTION_TARE), sent in hover before the final descent."""


@dataclass(frozen=True, slots=True)
class Land:
    pass


@dataclass(frozen=True, slots=True)
class Hold:
    pass


Command: TypeAlias = (Arm | Disarm | SetMode | VelocitySetpoint | AttitudeThrustSetpoint | GripperClose | GripperOpen
           | GripperTare | Land | Hold)
