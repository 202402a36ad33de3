"""What a phase handler gets instead of the runner: a context of narrow parts.

`FlightContext` is what the free-flight handlers (`phases/flight.py`) see: the mission, a read-only
view of the FSM, `fire(event)` (the one way to change the phase), guidance, perception, the run's
statistics, the obstacle geometry (`Site`), command pacing and the per-phase timers.
`GraspContext` adds what the grasp handlers (`phases/descend.py`, `phases/grasp.py`) own: the
controllers, the control mode zeta, the descent's look hover and the grasp attempt (and, for a dry
run, `dry_run`: its look hover and drop-off hover; None otherwise). The runner
(`runner.py`) builds one `GraspContext` and passes it to every handler; each handler's signature
says which view it may use. State groups are mutable (`phase_state.py`); the context never changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from gcs.force import ForceController, ThrustMapConfig
from gcs.force.tare import LoadCellTare
from gcs.force.thrust_probe import ThrustProbe, rotor_curve_prior
from gcs.mission.geometry import ClearanceMeter
from gcs.mission.schema import Mission
from gcs.perception import PerceptionPipeline
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.build import force_config
from gcs.planner.estimate_filter import EstimateLowPass
from gcs.planner.fsm import Phase
from gcs.planner.guidance import Guidance
from gcs.planner.low_level import LowLevel
from gcs.planner.observation import Observation
from gcs.planner.phase_state import CommandPacing, ControlMode, DescentState, DryRunState, GraspAttempt, PhaseTimers
from gcs.planner.stats import RunStats

__all__ = ["Controllers", "FlightContext", "GraspContext", "PhaseView", "Site"]


class PhaseView(Protocol):
    """The FSM as a handler may see it: read only (`MissionFsm` is one)."""

    @property
    def phase(self) -> Phase: ...

    @property
    def t_phase_s(self) -> float:
        """Vehicle time the current phase began [s]."""
        ...

    @property
    def abort_kind(self) -> AbortKind | None: ...

    @property
    def terminal(self) -> bool: ...


class Site:
    """The mission's obstacle geometry as the handlers ask it (hull clearance, membrane height)."""

    def __init__(self, mission: Mission) -> None:
        self._clearance = ClearanceMeter(mission.ellipses())
        self._has_obstacles = bool(mission.obstacles)
        self._body_radius_m = mission.vehicle.body_radius_m
        self._gripper_offset_m = mission.vehicle.gripper_offset_m

    def clearance_at(self, p_xy: tuple[float, float]) -> float:
        """Hull clearance [m] at p_xy to the mission's obstacle ellipses (inf without any)."""
        return self._clearance.distance(p_xy) - self._body_radius_m

    def landing_allowed(self, obs: Observation) -> bool:
        """No obstacle ellipse under the hull (a vertical landing here touches only the ground)."""
        if not self._has_obstacles:
            return True
        return bool(self._clearance.distance(obs.position_m[:2]) > self._body_radius_m)

    def membrane_gap(self, obs: Observation, top_z: float) -> float:
        """Height of the gripper membrane above `top_z` [m]."""
        return obs.position_m[2] - self._gripper_offset_m - top_z


class Controllers:
    """The GCS's own controllers: force (built once preflight read the hover thrust), the low level, the
    load cell's tare and the estimate filter force mode flies on."""

    def __init__(self, mission: Mission) -> None:
        m = mission
        self.mission_name = m.name
        self.empty_mass_kg = m.vehicle.mass_kg
        self.force_cfg = force_config(m)
        self.force: ForceController | None = None
        self.low_level = LowLevel(m.control)  # xy hold in force mode; `paper`: every phase (issue 11)
        self.estimate_lp = EstimateLowPass()  # the descent's centred / missed decisions (noisy estimate)
        self.load_cell = LoadCellTare(m.control.tare_hover_s, m.control.max_plausible_force_n,
                                      m.force.contact_threshold_n, m.force.force_filter_tau_s)
        self._last_force_t = -math.inf  # vehicle time of the last load-cell sample consumed
        self.thrust_probe: ThrustProbe | None = None  # the thrust measured in flight (issue 25)
        self.thrust_notes: list[str] = []  # what the thrust side said (missing parameters, the fit)

    def start_force(self, hover_thrust: float, probe: ThrustProbe | None = None, notes: list[str] | None = None,
                    max_thrust_n: float | None = None) -> None:
        """Build the force controller on the autopilot's hover thrust (at preflight), over the thrust curve
        the vehicle reported (`probe`: THR_MDL_FAC; issue 25), and keep the probe for the capacity check."""
        self.thrust_probe, self.thrust_notes = probe, list(notes or [])
        # the rotors' curve the fit assumes (an untuned vehicle's is convex): inverted here too, so that low
        # thrust in a hard push is what we ask for, not the linear map's overestimate (issue 25)
        curve = rotor_curve_prior(probe.curve)[0] if probe is not None else None
        self.force = ForceController(self.force_cfg, ThrustMapConfig(
            empty_mass_kg=self.empty_mass_kg, hover_thrust=hover_thrust, max_thrust_n=max_thrust_n,
            thr_mdl_fac=curve.thr_mdl_fac if curve is not None else 0.0,
            rotor_curve_factor=curve.rotor_curve_factor if curve is not None else None))

    @property
    def fc(self) -> ForceController:
        """The force controller (exists once preflight passed)."""
        if self.force is None:
            msg = f"mission {self.mission_name!r}: force mode before a passed preflight"
            raise RuntimeError(msg)
        return self.force

    def take_force_sample(self, obs: Observation) -> bool:
        """Whether `obs` carries a load-cell sample not consumed yet (and consume it)."""
        new = math.isfinite(obs.force_t_s) and obs.force_t_s > self._last_force_t
        if new:
            self._last_force_t = obs.force_t_s
        return new


@dataclass(frozen=True, slots=True)
class FlightContext:
    """What the free-flight handlers use (see the module doc)."""

    mission: Mission
    fsm: PhaseView
    fire: Callable[[ev.Event], None]
    guidance: Guidance
    perception: PerceptionPipeline
    stats: RunStats
    site: Site
    pacing: CommandPacing
    timers: PhaseTimers


@dataclass(frozen=True, slots=True)
class GraspContext(FlightContext):
    """What the grasp handlers use besides the flight's parts (they fall back to the approach)."""

    controllers: Controllers
    mode: ControlMode
    descent: DescentState
    grasp: GraspAttempt
    dry_run: DryRunState | None = None  # `--no-grasp`: the route without the grasp (`phases/dry_run.py`)
