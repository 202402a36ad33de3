"""A sans-IO PX4-like commander: arming, modes, takeoff/land/hold, offboard admission and failsafe.

Theory of operation
-------------------
The commander is a plain state machine driven by vehicle time ``t_s`` and a :class:`CommanderInput`
snapshot (world ENU, from the simulation). It never touches sockets or clocks. The autopilot face
(``hil_sim.px4.autopilot``) decodes MAVLink and calls:

* :meth:`Commander.arm` / :meth:`disarm`, :meth:`set_mode`, :meth:`takeoff`, :meth:`land`, :meth:`rtl`:
  each returns a :class:`CommandOutcome` with the MAV_RESULT PX4 would send and, on denial, the
  STATUSTEXT reason (PX4 answers TEMPORARILY_REJECTED for a denied transition, see
  shared/reference/px4-mavlink-facts.md §1.3);
* :meth:`offboard_setpoint` with an already decoded ENU setpoint (a ``hil_sim.px4.setpoints``
  setpoint; the MAVLink decoding lives in ``hil_sim.px4.setpoint_decoding``). Every accepted setpoint
  is the "offboard heartbeat" (§1.4);
* :meth:`update` once per control tick: runs the mode logic (touchdown -> idle -> auto-disarm after
  COM_DISARM_LAND, offboard loss after COM_OF_LOSS_T -> COM_OBL_RC_ACT) and returns the setpoint the
  flight stack must track, in ENU; what each mode flies (hold, takeoff, land, return) is the
  :class:`~hil_sim.px4.navigator.Navigator`'s.

Rules
-----
1. OFFBOARD is admitted (mode change or arming in OFFBOARD) only while the offboard signal is
   present: the newest setpoint is younger than COM_OF_LOSS_T (PX4's offboardCheck.cpp; the docs'
   "stream at > 2 Hz first" is advice to clients, not the test, so MAVSDK's set-then-start passes).
2. In OFFBOARD, a setpoint gap longer than COM_OF_LOSS_T is a loss: the commander leaves OFFBOARD for
   the COM_OBL_RC_ACT action; the manual modes 0-2 need manual control (``sim.realism.pilot``):
   without the pilot model they fall back to Hold (docs/deviations.md), with it and no RC present
   to NAV_RCL_ACT.
3. Disarming in the air is denied unless forced (param2 = 21196); arming needs the vehicle landed,
   upright and a mode that can arm.
4. After touchdown the vehicle is disarmed after COM_DISARM_LAND seconds (<= 0 disables it); an
   armed vehicle that never takes off is disarmed after COM_DISARM_PRFLT seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from aerocommon.px4 import Px4Mode  # the one PX4 mode table
from aerocommon.types import Vec3
from hil_sim.px4.navigator import HOLD_ON_ENTRY, Navigator
from hil_sim.px4.params import PARAM_SPECS, READ_ONLY, SPEC_BY_NAME
from hil_sim.px4.setpoints import IdleSetpoint, Setpoint

__all__ = [
    "FORCE_MAGIC",
    "CommandOutcome",
    "Commander",
    "CommanderInput",
    "tilt_from_quat",
]

FORCE_MAGIC = 21196  # PX4: param2 of ARM_DISARM that skips the checks

# MAV_RESULT values (common.xml) used here, kept local so this module needs no dialect import.
_ACCEPTED, _TEMP_REJECTED, _DENIED, _UNSUPPORTED, _FAILED = 0, 1, 2, 3, 4


# Modes this simulator can fly (no RC: MANUAL/ALTCTL/STABILIZED/MISSION are refused).
_RUNNABLE = {Px4Mode.POSCTL, Px4Mode.OFFBOARD, Px4Mode.AUTO_TAKEOFF, Px4Mode.AUTO_LOITER,
             Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND, Px4Mode.AUTO_READY}


@dataclass(frozen=True, slots=True)
class CommanderInput:
    """What the commander needs to know about the vehicle, world ENU / body FLU."""

    position_m: Vec3
    velocity_m_s: Vec3
    yaw_rad: float
    tilt_rad: float
    landed: bool


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """A MAV_RESULT and, when not accepted, the reason PX4 would put in a STATUSTEXT."""

    result: int
    reason: str | None = None

    @property
    def accepted(self) -> bool:
        return self.result == _ACCEPTED


@dataclass(slots=True)
class _Flags:
    ever_airborne: bool = False
    landed_since_s: float | None = None
    armed_at_s: float = 0.0
    events: list[str] = field(default_factory=list)


class Commander:
    """PX4-like arming and mode logic. All times are vehicle time in seconds.

    Args:
        home_m: ENU home position (the takeoff point) [m].
    """

    def __init__(self, home_m: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.params: dict[str, float] = {s.name: float(s.default) for s in PARAM_SPECS}
        self.armed = False
        self.mode = Px4Mode.AUTO_LOITER
        self.home_m = home_m
        self.failsafe = False
        self._last_sp_s: float | None = None
        self._offboard_sp: Setpoint | None = None
        self._nav = Navigator()
        self._f = _Flags()
        self._state: CommanderInput | None = None
        # Manual control (RC or joystick): None = the simulator has none (legacy: manual modes -> Hold);
        # set each tick by hil_sim.px4.failsafe when sim.realism.pilot is in use.
        self.rc_present: bool | None = None

    # ---- parameters -------------------------------------------------------------------------

    def set_param(self, name: str, value: float) -> float:
        """Set a parameter (clamped to its range); return the stored value.

        Raises:
            KeyError: unknown parameter name.
            ValueError: read-only parameter or non-finite value.
        """
        spec = SPEC_BY_NAME[name]
        if name in READ_ONLY:
            msg = f"parameter {name} is read-only (value {self.params[name]:g})"
            raise ValueError(msg)
        if not math.isfinite(value):
            msg = f"parameter {name}: value must be finite (got {value})"
            raise ValueError(msg)
        v = min(max(float(value), spec.minimum), spec.maximum)
        if spec.kind == "i":
            v = float(round(v))
        self.params[name] = v
        return v

    # ---- events for the autopilot (STATUSTEXT) ---------------------------------------------

    def pop_events(self) -> list[str]:
        """Messages PX4 would announce (mode changes by failsafe, auto-disarm); cleared on read."""
        ev, self._f.events = self._f.events, []
        return ev

    # ---- offboard signal --------------------------------------------------------------------

    def offboard_signal(self, t_s: float) -> bool:
        """Rule 2: the newest setpoint is younger than COM_OF_LOSS_T (PX4's offboard signal)."""
        return self._last_sp_s is not None and t_s - self._last_sp_s <= self.params["COM_OF_LOSS_T"]

    def offboard_admissible(self, t_s: float) -> bool:
        """Rule 1: PX4 admits OFFBOARD on the signal alone (one setpoint younger than COM_OF_LOSS_T)."""
        return self.offboard_signal(t_s)

    def offboard_setpoint(self, t_s: float, sp: Setpoint) -> None:
        """An accepted offboard setpoint (ENU), received at vehicle time ``t_s``."""
        self._last_sp_s = t_s
        self._offboard_sp = sp

    # ---- commands ---------------------------------------------------------------------------

    def arm(self, t_s: float, force: bool = False) -> CommandOutcome:
        if self.armed:
            return CommandOutcome(_ACCEPTED)
        st = self._state
        if not force:
            if st is None:
                return CommandOutcome(_TEMP_REJECTED, "Arming denied: no vehicle state yet")
            if not st.landed:
                return CommandOutcome(_TEMP_REJECTED, "Arming denied: vehicle not landed")
            if st.tilt_rad > math.radians(30.0):
                return CommandOutcome(_TEMP_REJECTED, f"Arming denied: tilt {math.degrees(st.tilt_rad):.0f} deg > 30 deg")
            if self.mode not in _RUNNABLE or self.mode in (Px4Mode.AUTO_LAND, Px4Mode.AUTO_RTL):
                return CommandOutcome(_TEMP_REJECTED, f"Arming denied: mode {self.mode.name} cannot arm")
            if self.mode is Px4Mode.OFFBOARD and not self.offboard_admissible(t_s):
                return CommandOutcome(_TEMP_REJECTED, "Arming denied: no offboard signal")
        self.armed = True
        self.failsafe = False
        landed_since = t_s if st is None or st.landed else None  # the preflight auto-disarm counts from arming
        self._f = _Flags(armed_at_s=t_s, landed_since_s=landed_since, events=self._f.events)
        self._nav.rtl_phase = "climb"
        if st is not None:
            self.home_m = st.position_m
            self._nav.hold_at(st)
        return CommandOutcome(_ACCEPTED)

    def disarm(self, t_s: float, force: bool = False) -> CommandOutcome:
        if not self.armed:
            return CommandOutcome(_ACCEPTED)
        st = self._state
        if not force and st is not None and not st.landed:
            return CommandOutcome(_TEMP_REJECTED, "Disarming denied: not landed")
        self._disarm()
        return CommandOutcome(_ACCEPTED)

    def set_mode(self, t_s: float, mode: Px4Mode) -> CommandOutcome:
        if mode is self.mode:
            return CommandOutcome(_ACCEPTED)
        manual = mode in (Px4Mode.ALTCTL, Px4Mode.STABILIZED, Px4Mode.MANUAL) and bool(self.rc_present)
        if mode not in _RUNNABLE and not manual:
            return CommandOutcome(_TEMP_REJECTED, f"Mode {mode.name} unavailable: no manual control in the simulator")
        if mode is Px4Mode.OFFBOARD and not self.offboard_admissible(t_s):
            return CommandOutcome(_TEMP_REJECTED, "Switching to Offboard denied: no offboard signal (stream setpoints first)")
        if mode is Px4Mode.AUTO_TAKEOFF:
            return self.takeoff(t_s, None)
        self._enter(mode)
        return CommandOutcome(_ACCEPTED)

    def takeoff(self, t_s: float, altitude_rel_m: float | None) -> CommandOutcome:
        """NAV_TAKEOFF: climb to ``altitude_rel_m`` above home (None: MIS_TAKEOFF_ALT), then hold."""
        if not self.armed:
            return CommandOutcome(_TEMP_REJECTED, "Takeoff denied: disarmed")
        if altitude_rel_m is not None and not (0.0 < altitude_rel_m <= 500.0):
            return CommandOutcome(_DENIED, f"Takeoff denied: altitude {altitude_rel_m:.1f} m outside (0, 500]")
        alt = self.params["MIS_TAKEOFF_ALT"] if altitude_rel_m is None else altitude_rel_m
        self._nav.takeoff_alt_m = self.home_m[2] + alt
        self._enter(Px4Mode.AUTO_TAKEOFF)
        return CommandOutcome(_ACCEPTED)

    def land(self, t_s: float) -> CommandOutcome:
        self._enter(Px4Mode.AUTO_LAND)
        return CommandOutcome(_ACCEPTED)

    def rtl(self, t_s: float) -> CommandOutcome:
        if not self.armed or (self._state is not None and self._state.landed):
            return CommandOutcome(_TEMP_REJECTED, "Return denied: not flying")
        self._enter(Px4Mode.AUTO_RTL)
        return CommandOutcome(_ACCEPTED)

    # ---- the tick ---------------------------------------------------------------------------

    def update(self, t_s: float, state: CommanderInput) -> Setpoint:
        """Run the mode logic at vehicle time ``t_s``; return the setpoint for the flight stack."""
        self._state = state
        if self._nav.hold is None:
            self._nav.hold_at(state)
        if not self.armed:
            return IdleSetpoint()
        f = self._f
        if not state.landed:
            f.ever_airborne = True
            f.landed_since_s = None
        elif f.landed_since_s is None:
            f.landed_since_s = t_s
        if self._auto_disarm(t_s):
            return IdleSetpoint()
        if self.mode is Px4Mode.OFFBOARD and not self.offboard_signal(t_s):
            self._offboard_lost()
        return self._mode_setpoint(state)

    # ---- internals --------------------------------------------------------------------------

    def _auto_disarm(self, t_s: float) -> bool:
        f = self._f
        if f.landed_since_s is None:
            return False
        if f.ever_airborne:
            delay = self.params["COM_DISARM_LAND"]
            reason = "landing detected"
        else:
            delay = self.params["COM_DISARM_PRFLT"]
            reason = "no takeoff after arming"
        # PX4 also counts the landed time in AUTO.LAND only after touchdown; takeoff resets it.
        if self.mode is Px4Mode.AUTO_TAKEOFF:
            return False
        if delay > 0.0 and t_s - f.landed_since_s >= delay:
            self._disarm()
            self._f.events.append(f"Disarmed by auto-disarm: {reason}")
            return True
        return False

    def _disarm(self) -> None:
        self.armed = False
        if self.mode in (Px4Mode.AUTO_LAND, Px4Mode.AUTO_TAKEOFF, Px4Mode.AUTO_RTL):
            self.mode = Px4Mode.AUTO_LOITER
        self.failsafe = False

    # ---- pilot and failsafes (driven by hil_sim.px4.failsafe) ------------------------------------

    @property
    def airborne(self) -> bool:
        """Airborne at least once since arming."""
        return self.armed and self._f.ever_airborne

    def hold_here(self) -> None:
        """Latch the hold setpoint at the present state (the pilot released the sticks)."""
        if self._state is not None:
            self._nav.hold_at(self._state)

    def announce(self, text: str) -> None:
        """Queue a STATUSTEXT for the autopilot."""
        self._f.events.append(text)

    def pilot_takeover(self, mode: Px4Mode) -> None:
        """The pilot switches to POSCTL/ALTCTL (PX4 gives the pilot's switch priority over OFFBOARD)."""
        if not self.armed:
            return
        self.announce(f"Pilot took over: {mode.name}")
        self.failsafe = False
        self._enter(mode)

    def failsafe_action(self, action: str, reason: str) -> None:
        """hold / return / land / terminate / disarm, with the reason announced."""
        self.failsafe = True
        self.announce(reason)
        if action in ("terminate", "disarm"):
            self._disarm()
            return
        target = {"return": Px4Mode.AUTO_RTL, "land": Px4Mode.AUTO_LAND}.get(action, Px4Mode.AUTO_LOITER)
        if target is Px4Mode.AUTO_RTL and self._state is not None and self._state.landed:
            target = Px4Mode.AUTO_LAND
        self._enter(target)

    def _offboard_lost(self) -> None:
        act = int(self.params["COM_OBL_RC_ACT"])
        self.failsafe = True
        if self.rc_present is not None and act in (0, 1, 2):
            if self.rc_present:  # PX4: Position/Altitude/Stabilized for the pilot
                mode = (Px4Mode.POSCTL, Px4Mode.ALTCTL, Px4Mode.STABILIZED)[act]
                self._f.events.append(f"Failsafe: offboard control lost, switching to {mode.name}")
                self._enter(mode)
            else:  # the manual mode cannot run without manual control: PX4 falls back to NAV_RCL_ACT
                action = {1: "hold", 2: "return", 3: "land"}.get(int(self.params["NAV_RCL_ACT"]), "disarm")
                self.failsafe_action(action, f"Failsafe: offboard control lost, no manual control, {action}")
            return
        if act in (6, 7):
            self._f.events.append("Failsafe: offboard control lost, disarming")
            self._disarm()
            self.mode = Px4Mode.AUTO_LOITER  # the offboard signal is gone: do not stay in OFFBOARD
            return
        target = {3: Px4Mode.AUTO_RTL, 4: Px4Mode.AUTO_LAND}.get(act, Px4Mode.AUTO_LOITER)
        self._f.events.append(f"Failsafe: offboard control lost, switching to {target.name}")
        self._enter(target)

    def _enter(self, mode: Px4Mode) -> None:
        st = self._state
        if st is not None and mode in HOLD_ON_ENTRY:
            self._nav.hold_at(st)
        if mode is Px4Mode.AUTO_RTL:
            self._nav.rtl_phase = "climb"
        if mode is Px4Mode.OFFBOARD:
            self.failsafe = False
        self.mode = mode

    def _mode_setpoint(self, st: CommanderInput) -> Setpoint:
        # Takeoff reached switches to Loiter, home reached to Land; neither re-latches the hold point.
        sp, self.mode = self._nav.setpoint(self.mode, st, self.home_m, self.params, self._offboard_sp)
        return sp


def tilt_from_quat(q_wxyz: NDArray[np.float64] | tuple[float, ...]) -> float:
    """Angle between body z and world z [rad] for a (w, x, y, z) body->world quaternion."""
    _, x, y, _ = q_wxyz
    cz = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, cz)))
