"""A pilot and PX4's link/RC/battery failsafes (issue 12 item 5), sans-IO, driven by the autopilot tick.

* RC presence: a safety pilot's transmitter (``sim.realism.pilot.rc_present``) or a client's
  MANUAL_CONTROL (QGC's joystick: present while it streams, lost after COM_RC_LOSS_T).
* A scripted pilot (``sim.realism.pilot.script``): at a vehicle time, take over in POSCTL/ALTCTL
  (PX4 leaves OFFBOARD for the pilot's mode at once), lose or regain the RC link.
* Failsafes with PX4's parameters and defaults (commander_params.yaml / navigator_params.yaml):
  data-link loss after COM_DL_LOSS_T (10 s) -> NAV_DLL_ACT (0 = disabled); RC loss after
  COM_RC_LOSS_T (0.5 s) -> NAV_RCL_ACT (2 = Return) unless the mode is excepted by COM_RCL_EXCEPT;
  each action after a hold of COM_FAIL_ACT_T (5 s), as PX4's failsafe "hold, then act" delay;
  battery below BAT_LOW_THR (15 %) warns, below BAT_CRIT_THR (7 %) -> COM_LOW_BAT_ACT
  (0 = warning only), below BAT_EMERGEN_THR (5 %) land if COM_LOW_BAT_ACT > 0.
Every change is announced with a STATUSTEXT through the commander's events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerocommon.px4 import Px4Mode
from hil_sim.config.realism import PilotRealism
from hil_sim.px4.commander import Commander
from hil_sim.px4.setpoints import TrajectorySetpoint

__all__ = ["DLL_ACTIONS", "FAILSAFE_PARAMS", "Failsafes", "RCL_ACTIONS"]

# The commander parameters this module honours (offered on the wire only when it is enabled).
FAILSAFE_PARAMS = frozenset({"COM_DL_LOSS_T", "NAV_DLL_ACT", "COM_RC_LOSS_T", "NAV_RCL_ACT", "COM_RCL_EXCEPT",
                             "COM_FAIL_ACT_T", "BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR", "COM_LOW_BAT_ACT"})

# NAV_DLL_ACT: 0 disabled, 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm (PX4 navigator_params).
DLL_ACTIONS: dict[int, str] = {1: "hold", 2: "return", 3: "land", 5: "terminate", 6: "disarm"}
# NAV_RCL_ACT: 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm (0 is not a valid value in PX4 >= 1.14).
RCL_ACTIONS: dict[int, str] = {1: "hold", 2: "return", 3: "land", 5: "terminate", 6: "disarm"}
_MANUAL_MODES = (Px4Mode.POSCTL, Px4Mode.ALTCTL, Px4Mode.STABILIZED)
_EXCEPT_BIT = {Px4Mode.AUTO_MISSION: 1, Px4Mode.AUTO_LOITER: 2, Px4Mode.OFFBOARD: 4}


@dataclass(slots=True)
class _Pending:
    action: str
    reason: str
    at_s: float


class Failsafes:
    """RC presence, the scripted pilot and PX4's DLL/RC-loss/battery failsafes for one commander."""

    def __init__(self, commander: Commander, cfg: PilotRealism) -> None:
        self.c = commander
        self.cfg = cfg
        self.rc_link = cfg.rc_present  # the transmitter's link (scripted loss/regain)
        self._script = sorted((a for a in cfg.script if a.t_s is not None), key=lambda a: a.t_s or 0.0)
        self._on_event = [a for a in cfg.script if a.on_event is not None]
        self._event_t: dict[str, float] = {}
        self._manual_t: float | None = None
        self._gcs_t: float | None = None
        self.rc_lost = False
        self.dl_lost = False
        self._pending: _Pending | None = None
        self._bat_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency
        self.sticks: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._deflected = False

    # ---- inputs -------------------------------------------------------------------------------

    def gcs_heartbeat(self, t_s: float) -> None:
        self._gcs_t = t_s
        if self.dl_lost:
            self.dl_lost = False
            self.c.announce("Data link regained")

    def manual_control(self, t_s: float, sticks: tuple[float, float, float, float] | None = None) -> None:
        """A MANUAL_CONTROL (joystick) at ``t_s``; ``sticks`` normalised forward, right, up, yaw in [-1, 1]."""
        self._manual_t = t_s
        if sticks is not None:
            self.sticks = sticks

    def stick_setpoint(self, yaw_enu_rad: float, speed_m_s: float) -> TrajectorySetpoint | None:
        """In POSCTL/ALTCTL/STABILIZED with deflected sticks: PX4's manual velocity setpoint (else None).

        On release the vehicle brakes (zero velocity) and locks its position once slower than 0.3 m/s,
        as PX4's position lock does.
        """
        c, cfg = self.c, self.cfg
        if not c.armed or c.mode not in _MANUAL_MODES:
            return None
        fwd, right, up, yaw = (min(1.0, max(-1.0, v)) for v in self.sticks)
        if max(abs(fwd), abs(right), abs(up), abs(yaw)) <= cfg.stick_deadzone:
            if not self._deflected:
                return None
            if speed_m_s > 0.3:
                return TrajectorySetpoint.velocity((0.0, 0.0, 0.0), yaw_rate_rad_s=0.0)
            self._deflected = False
            c.hold_here()
            return None
        self._deflected = True
        v = cfg.stick_vel_xy_m_s
        cy, sy = math.cos(yaw_enu_rad), math.sin(yaw_enu_rad)
        vx = v * (fwd * cy + right * sy)  # body forward/right to ENU (right = -left)
        vy = v * (fwd * sy - right * cy)
        vz = up * (cfg.stick_vel_up_m_s if up > 0.0 else cfg.stick_vel_down_m_s)
        return TrajectorySetpoint.velocity((vx, vy, vz), yaw_rate_rad_s=-math.radians(cfg.stick_yaw_rate_deg_s) * yaw)

    def rc_present(self, t_s: float) -> bool:
        joystick = self._manual_t is not None and t_s - self._manual_t <= self.c.params["COM_RC_LOSS_T"]
        return self.rc_link or joystick

    # ---- the tick -----------------------------------------------------------------------------

    def update(self, t_s: float, battery_fraction: float) -> None:
        c = self.c
        while self._script and (self._script[0].t_s or 0.0) <= t_s:
            a = self._script.pop(0)
            self._apply_script(t_s, a.action, a.sticks)
        self._events(t_s)
        rc = self.rc_present(t_s)
        c.rc_present = rc
        had_rc = self.cfg.rc_present or self._manual_t is not None
        if had_rc and not rc and not self.rc_lost:
            self.rc_lost = True
            self._trigger(t_s, "rc", int(c.params["NAV_RCL_ACT"]), RCL_ACTIONS, "Manual control lost")
        elif rc and self.rc_lost:
            self.rc_lost = False
            c.announce("Manual control regained")
        dll_t = c.params["COM_DL_LOSS_T"]
        if self._gcs_t is not None and not self.dl_lost and t_s - self._gcs_t > dll_t:
            self.dl_lost = True
            self._trigger(t_s, "dl", int(c.params["NAV_DLL_ACT"]), DLL_ACTIONS, "Data link lost")
        self._battery(t_s, battery_fraction)
        p = self._pending
        if p is not None and t_s >= p.at_s:
            self._pending = None
            if c.armed:
                c.failsafe_action(p.action, p.reason)

    def _events(self, t_s: float) -> None:
        c, ev = self.c, self._event_t
        if c.armed:
            ev.setdefault("armed", t_s)
            if c.airborne:
                ev.setdefault("airborne", t_s)
            if c.mode is Px4Mode.OFFBOARD:
                ev.setdefault("offboard", t_s)
        due = [a for a in self._on_event if a.on_event in ev and t_s >= ev[a.on_event] + a.after_s]
        for a in due:
            self._on_event.remove(a)
            self._apply_script(t_s, a.action, a.sticks)

    def _apply_script(self, t_s: float, action: str, sticks: tuple[float, float, float, float] = (0, 0, 0, 0)) -> None:
        c = self.c
        if action == "sticks":
            self.sticks = sticks
            return
        if action in ("posctl", "altctl"):
            mode = Px4Mode.POSCTL if action == "posctl" else Px4Mode.ALTCTL
            self._pending = None
            c.pilot_takeover(mode)
        elif action == "rc_loss":
            self.rc_link = False
        elif action == "rc_regain":
            self.rc_link = True

    def _trigger(self, t_s: float, kind: str, act: int, table: dict[int, str], reason: str) -> None:
        c = self.c
        if not c.armed:
            c.announce(reason)
            return
        if kind == "rc" and int(c.params["COM_RCL_EXCEPT"]) & _EXCEPT_BIT.get(c.mode, 0):
            c.announce(f"{reason} (ignored in {c.mode.name}: COM_RCL_EXCEPT)")
            return
        action = table.get(act)
        if action is None:
            c.announce(f"{reason} (no action: {'NAV_RCL_ACT' if kind == 'rc' else 'NAV_DLL_ACT'} = {act})")
            return
        delay = c.params["COM_FAIL_ACT_T"]
        if delay > 0.0 and action not in ("terminate", "disarm"):
            c.failsafe_action("hold", f"Failsafe: {reason.lower()}, {action} in {delay:g} s")
        self._pending = _Pending(action, f"Failsafe: {reason.lower()}, {action}", t_s + delay)

    def _battery(self, t_s: float, frac: float) -> None:
        c = self.c
        level = 3 if frac <= c.params["BAT_EMERGEN_THR"] else 2 if frac <= c.params["BAT_CRIT_THR"] else (
            1 if frac <= c.params["BAT_LOW_THR"] else 0)
        if level <= self._bat_level:
            return
        self._bat_level = level
        act = int(c.params["COM_LOW_BAT_ACT"])  # 0 warning, 2 land, 3 return at critical then land
        pct = round(frac * 100)
        if level == 1:
            c.announce(f"Low battery level ({pct} %)")
        elif level == 2:
            c.announce(f"Critical battery level ({pct} %)")
            if act in (2, 3) and c.armed:
                c.failsafe_action("land" if act == 2 else "return", "Failsafe: critical battery")
        elif level == 3:
            c.announce(f"Emergency battery level ({pct} %)")
            if act > 0 and c.armed:
                c.failsafe_action("land", "Failsafe: emergency battery, landing")
