"""The safety supervisor around the control loop (sans-IO): bad input or a failing core -> safe action.

Theory of operation
-------------------
`SafetySupervisor.tick(inputs)` stands between the IO layer and the runner: it feeds the tick's
camera frames to perception (`MissionRunner.perceive`; a failure there is a fault like a dead task),
then runs the tick under the rules below and returns the whole `TickOutput` (commands, the signal
row, the perceived frames, wants_frames, ...: `gcs.planner.tick`).
1. `InputCheck` judges the inputs: every value finite, and every stream younger than its age limit
   on vehicle time (position, attitude, load cell once it has reported unless a dry run ignores it,
   camera while the mission wants frames). Vehicle time is the newest stamp of any stream, so a frozen LOCAL_POSITION_NED
   while ATTITUDE keeps coming is seen as stale position.
2. A fault (bad input, a dead task reported through `report_dead_task`, an exception raised by the
   runner) is handed to the runner once as `InternalError`; the FSM then goes to `abort_land`,
   where the runner commands the autopilot's HOLD, then LAND where the obstacles allow (DESIGN.md).
   A non-finite observation is never given to the runner: HOLD is sent at once and the runner's
   abort handler takes over once the input is finite again.
3. If the runner raises again (it cannot even abort), the supervisor stops asking it and issues the
   fallback itself: no setpoints, HOLD, then LAND after `hold_s`; `fallback_done` tells the IO layer
   that the vehicle is in the autopilot's hands and the loop can end.
Setpoints stop at the first fault: the abort handlers send none, and the fallback never does.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from gcs.autopilot import FlightMode
from gcs.perception import CameraFrame
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation
from gcs.planner.runner import MissionRunner, StepRecord
from gcs.planner.tick import PerceivedFrame, StreamStamps, TickInputs, TickOutput

__all__ = ["GRIPPER_SILENT", "InputCheck", "SafetySupervisor", "StreamLimits", "StreamStamps"]

GRIPPER_SILENT = "stale load cell"  # the load cell is the gripper's: its silence is `gripper_lost`

log = logging.getLogger(__name__)

# phases in which the camera must deliver (it streams then: `MissionRunner.wants_frames`)
_CAMERA_PHASES = (Phase.APPROACH,)


@dataclass(frozen=True, slots=True)
class StreamLimits:
    """Largest age of each input stream on vehicle time [s] before it counts as stale.

    The defaults are some 10-50 telemetry periods at PX4's onboard rates (position 30 Hz, attitude
    50-100 Hz, gripper status 100 Hz) and 10 camera frames at 10 Hz: far above jitter, far below
    the time a vehicle needs to hit something at approach speed.
    """

    position_s: float = 0.5
    attitude_s: float = 0.5
    force_s: float = 0.5
    camera_s: float = 1.5


class InputCheck:
    """Finite and fresh inputs, or the reason they are not."""

    def __init__(self, limits: StreamLimits | None = None, *, camera: bool = False, load_cell: bool = True) -> None:
        self.limits = limits or StreamLimits()
        self.camera = camera  # the mission flies with a camera that must deliver in `_CAMERA_PHASES`
        self.load_cell = load_cell  # False: a dry run, whose gripper (if any) may fall silent
        self._camera_wanted_since: float | None = None

    def check(self, obs: Observation, stamps: StreamStamps, phase: Phase) -> str | None:
        values = {"position": obs.position_m, "velocity": obs.velocity_m_s, "attitude": obs.q_wxyz,
                  "yaw": (obs.yaw_rad, obs.yaw_rate_rad_s), "time": (obs.t_s,)}
        for name, v in values.items():
            if not all(math.isfinite(x) for x in v):
                return f"non-finite {name} in telemetry: {tuple(v)}"
        if math.isfinite(obs.force_t_s) and not math.isfinite(obs.force_n):
            return f"non-finite load-cell force: {obs.force_n}"
        now = obs.t_s
        lim = self.limits
        for name, t, limit in (("position", stamps.position_t_s, lim.position_s),
                               ("attitude", stamps.attitude_t_s, lim.attitude_s)):
            if phase is not Phase.PREFLIGHT and not math.isfinite(t):
                return f"no {name} telemetry"
            if math.isfinite(t) and now - t > limit:
                return f"stale {name}: newest sample {now - t:.2f} s old (limit {limit:g} s)"
        if self.load_cell and math.isfinite(stamps.force_t_s) and now - stamps.force_t_s > lim.force_s:
            return f"{GRIPPER_SILENT}: newest sample {now - stamps.force_t_s:.2f} s old (limit {lim.force_s:g} s)"
        if self.camera and phase in _CAMERA_PHASES:
            self._camera_wanted_since = self._camera_wanted_since if self._camera_wanted_since is not None else now
            newest = stamps.camera_t_s if math.isfinite(stamps.camera_t_s) else self._camera_wanted_since
            newest = max(newest, self._camera_wanted_since)  # the stream restarts on phase entry
            if now - newest > lim.camera_s:
                return f"stale camera: no frame for {now - newest:.2f} s (limit {lim.camera_s:g} s)"
        else:
            self._camera_wanted_since = None
        return None


class SafetySupervisor:
    """Runs the runner's tick under supervision (see the module doc).

    Args:
        runner: the mission core.
        check: the input rules (default limits; camera off).
        hold_s: fallback only: HOLD this long before LAND [s].
    """

    def __init__(self, runner: MissionRunner, check: InputCheck | None = None, *, hold_s: float = 2.0) -> None:
        self.runner = runner
        self.check = check or InputCheck()
        self.hold_s = hold_s
        self.fault: str | None = None  # the first fault, for the log
        self.fallback_since: float | None = None  # the runner failed twice: the supervisor flies the abort
        self.fallback_done = False
        self._dead: list[str] = []
        self._hold_sent = self._land_sent = False
        self._nonfinite_since: float | None = None
        self._step_record: StepRecord | None = None  # what the runner's step of this tick produced

    def report_dead_task(self, name: str, exc: BaseException) -> None:
        """A background task (camera feed, a command) ended with an exception: a fault at the next tick."""
        self._dead.append(f"task {name} died: {type(exc).__name__}: {exc}")

    def _raise_fault(self, t_s: float, reason: str) -> None:
        if self.fault is None:
            self.fault = reason
            log.error("safety supervisor: %s (phase %s, t=%.2f s)", reason, self.runner.phase.value, t_s)
            if reason.startswith(GRIPPER_SILENT):  # the gripper (its own component) fell silent: its own kind
                self.runner.handle(ev.LimitExceeded(t_s, AbortKind.GRIPPER_LOST, f"phase {self.runner.phase.value}: "
                                                    f"no UG_GRIPPER_STATUS, {reason}"))
                return
            self.runner.fail(t_s, reason)

    @property
    def done(self) -> bool:
        return self.runner.done

    def handle(self, event: ev.Event) -> None:
        """An event only the IO layer sees (LinkLost, CommandRejected, OperatorAbort): to the runner."""
        self.runner.handle(event)

    def tick(self, inputs: TickInputs) -> TickOutput:
        """One control tick: perception on the frames, then the runner's tick or the safe action on a fault."""
        self._step_record = None
        frames = self._perceive(inputs.frames)
        commands = self._commands(inputs.obs, inputs.stamps)
        r, rec = self.runner, self._step_record
        return TickOutput(commands, r.phase, r.zeta, r.done, r.fsm.abort_kind, r.fsm.abort_reason, r.wants_frames,
                          row=rec.row if rec is not None else None, frames=frames,
                          mpc=rec.mpc if rec is not None else None, perceived=rec.perceived if rec is not None else None)

    def _perceive(self, frames: tuple[CameraFrame, ...]) -> tuple[PerceivedFrame, ...]:
        out: list[PerceivedFrame] = []
        try:
            for frame in frames:
                out.append(self.runner.perceive(frame))
        except Exception as exc:  # perception failing is an internal error like any other
            self.report_dead_task("perception", exc)
        return tuple(out)

    def _step(self, obs: Observation) -> list[ev.Command]:
        out = self.runner.step(obs)
        self._step_record = self.runner.last_step
        return out

    def _commands(self, obs: Observation, stamps: StreamStamps) -> list[ev.Command]:
        if self.fallback_since is not None:
            return self._ours(self._fallback(obs))
        phase = self.runner.phase
        reason = self._dead.pop(0) if self._dead else None
        if reason is None and not self.runner.done:
            reason = self.check.check(obs, stamps, phase)
        finite = reason is None or not reason.startswith("non-finite")
        if reason is not None:
            self._raise_fault(obs.t_s, reason)
        if not finite:  # never feed NaN to the core: HOLD once, and leave it holding while it lasts
            self._nonfinite_since = self._nonfinite_since if self._nonfinite_since is not None else obs.t_s
            if math.isfinite(obs.t_s) and obs.t_s - self._nonfinite_since >= self.hold_s:
                self.fallback_done = True  # no usable position to land on: the autopilot holds
            if self._hold_sent or self.runner.phase is Phase.ABORTED:
                return []
            self._hold_sent = True
            return self._ours([ev.Hold()])
        self._nonfinite_since = None
        try:
            return self._step(obs)
        except Exception as exc:  # the one place that catches everything: a fault becomes the safe action
            log.exception("mission runner failed in phase %s", phase.value)
            text = f"{type(exc).__name__} in phase {phase.value}: {exc}"
            if self.fault is None:
                self._raise_fault(obs.t_s, text)
                try:
                    return self._step(obs)  # the abort handler's first commands
                except Exception:
                    log.exception("mission runner failed again while aborting")
            return self._fallback_start(obs)

    def _ours(self, out: list[ev.Command]) -> list[ev.Command]:
        self.runner.note_commanded(out)  # the modes we command are not a takeover
        return out

    def _fallback_start(self, obs: Observation) -> list[ev.Command]:
        self.fallback_since = obs.t_s
        return self._ours(self._fallback(obs))

    def _fallback(self, obs: Observation) -> list[ev.Command]:
        """HOLD at once, LAND after `hold_s` (where the obstacles allow), then hand over."""
        assert self.fallback_since is not None
        out: list[ev.Command] = []
        if not self._hold_sent:
            self._hold_sent = True
            out.append(ev.Hold())
        pos_ok = all(math.isfinite(x) for x in obs.position_m)
        if not self._land_sent and obs.t_s - self.fallback_since >= self.hold_s:
            if pos_ok and self.runner.landing_allowed(obs):
                self._land_sent = True
                out.append(ev.Land())
            else:  # unknown position or above an obstacle: leave it holding (PX4's own failsafes remain)
                self.fallback_done = True
        if self._land_sent or not obs.armed or obs.mode == FlightMode.LAND:
            self.fallback_done = self.fallback_done or self._land_sent or not obs.armed
        return out
