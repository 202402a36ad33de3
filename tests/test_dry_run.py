"""Issue 22 item 5: the dry run (`aerograsp run --no-grasp`), sans-IO.

The FSM's dry chain, the runner's preflight without a gripper, and a whole dry mission flown by the
runner against a kinematic vehicle (it flies the velocity it is told, exactly): the phases are the route's
and no gripper command is ever emitted. The summary's dry-run verdict and the executor's guard are pure.
The flights on the bundled simulator are tests/test_dry_run_e2e.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from gcs.autopilot import FlightMode
from gcs.cli import build_parser
from gcs.flight.executor import CommandExecutor
from gcs.flight.options import RunOptions
from gcs.flight.summary import DRY_RUN_NULL, flight_summary
from gcs.mission import MissionStateError, load_mission
from gcs.mission.schema import Mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.build import mpc_config
from gcs.planner.fsm import MissionFsm, Phase
from gcs.planner.observation import Observation, PreflightReport
from gcs.planner.phases import dry_run
from gcs.planner.phases.look_hover import LOOK_WAIT_S
from gcs.planner.runner import MissionRunner
from gcs.planner.stats import RunStats

ROOT = Path(__file__).resolve().parents[1]
GOOD = {"COM_OF_LOSS_T": 1.0, "MPC_THR_HOVER": 0.5}
ROUTE = ["preflight", "takeoff", "approach", "transit", "return", "land", "done"]
GRIPPER_COMMANDS = (ev.GripperOpen, ev.GripperClose, ev.GripperTare)
DRY_CHAIN = [ev.PreflightPassed(1.0), ev.TakeoffReached(5.0, 1.5), ev.DryRunLooked(30.0, False),
             ev.DryRunOverDropoff(45.0), ev.AtHome(70.0), ev.Landed(80.0, 0.1)]


@pytest.fixture(name="mission", scope="module")
def fixture_mission() -> Mission:
    return load_mission(ROOT / "tests" / "data" / "missions" / "e2e_short.yaml")


@pytest.fixture(name="mpc", scope="module")
def fixture_mpc(mission: Mission) -> TrajectoryMpc:
    return TrajectoryMpc(mpc_config(mission))


@dataclass
class KinematicVehicle:
    """Flies the commanded velocity exactly; takes the modes, the arm and the disarm it is told; rests
    at the mission's rest height; reports no gripper (a stock PX4)."""

    rest_z: float
    pos: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yaw_rate: float = 0.0
    mode: FlightMode = FlightMode.UNKNOWN
    armed: bool = False

    def __post_init__(self) -> None:
        self.pos[2] = self.rest_z

    def obs(self, t: float) -> Observation:
        landed = self.pos[2] <= self.rest_z + 0.005
        return Observation(t_s=t, position_m=(self.pos[0], self.pos[1], self.pos[2]), velocity_m_s=self.vel,
                           q_wxyz=(math.cos(self.yaw / 2), 0.0, 0.0, math.sin(self.yaw / 2)), yaw_rad=self.yaw,
                           yaw_rate_rad_s=self.yaw_rate, armed=self.armed, mode=self.mode, landed=landed)

    def apply(self, commands: list[ev.Command], dt: float) -> None:
        for c in commands:
            match c:
                case ev.SetMode(mode=m):
                    self.mode = FlightMode(m)
                case ev.Arm():
                    self.armed = True
                case ev.Disarm():
                    self.armed = False
                case ev.Land():
                    self.mode = FlightMode.LAND
                case ev.VelocitySetpoint(velocity_m_s=v, yaw_rate_rad_s=r):
                    self.vel, self.yaw_rate = v, r
        if not self.armed:
            self.vel, self.yaw_rate = (0.0, 0.0, 0.0), 0.0
        elif self.mode is FlightMode.LAND:
            self.vel, self.yaw_rate = (0.0, 0.0, -0.5), 0.0
        for i in range(3):
            self.pos[i] += self.vel[i] * dt
        if self.pos[2] < self.rest_z:
            self.pos[2] = self.rest_z
            self.vel = (self.vel[0], self.vel[1], 0.0)
        self.yaw = math.remainder(self.yaw + self.yaw_rate * dt, 2.0 * math.pi)


def _fly_dry(mission: Mission, mpc: TrajectoryMpc, t_max_s: float = 200.0) -> tuple[MissionRunner, list[ev.Command]]:
    """A whole dry mission on the kinematic vehicle at 50 Hz; returns the runner and every command."""
    r = MissionRunner(mission, mpc=mpc, dry_run=True)
    r.preflight(PreflightReport(True, GOOD, -1, True, gripper="no gripper heard"), 0.0)
    v = KinematicVehicle(rest_z=mission.home.position_m[2] + mission.vehicle.rest_height_m)
    dt, t, sent = 0.02, 0.0, []
    while not r.done and t < t_max_s:
        out = r.step(v.obs(t))
        sent.extend(out)
        v.apply(out, dt)
        t += dt
    return r, sent


class TestDryRunFsm:
    def test_that_the_dry_chain_is_the_route_without_the_grasp(self) -> None:
        fsm = MissionFsm("m")
        for e in DRY_CHAIN:
            fsm.handle(e)
        assert fsm.phase is Phase.DONE and fsm.abort_reason is None
        assert [p["name"] for p in fsm.phases(85.0)] == ROUTE

    @pytest.mark.parametrize(("events", "illegal"), [
        (DRY_CHAIN[:2], ev.DryRunOverDropoff(20.0)),  # the drop-off hover belongs to the transit
        (DRY_CHAIN[:3], ev.DryRunLooked(40.0, True)),  # the look belongs to the approach
    ])
    def test_that_the_dry_events_are_legal_only_where_the_dry_run_fires_them(self, events: list[ev.Event],
                                                                             illegal: ev.Event) -> None:
        fsm = MissionFsm("m")
        for e in events:
            fsm.handle(e)
        with pytest.raises(MissionStateError):
            fsm.handle(illegal)


class TestDryRunPreflight:
    def test_that_a_dry_run_takes_off_without_any_gripper(self, mission: Mission, mpc: TrajectoryMpc) -> None:
        r = MissionRunner(mission, mpc=mpc, dry_run=True)
        r.preflight(PreflightReport(True, GOOD, -1, True, gripper="gripper (none heard)"), 0.1)
        assert r.phase is Phase.TAKEOFF and r.fsm.abort_reason is None

    def test_that_a_grasp_mission_still_refuses_a_silent_gripper(self, mission: Mission, mpc: TrajectoryMpc) -> None:
        r = MissionRunner(mission, mpc=mpc)
        r.preflight(PreflightReport(True, GOOD, -1, True, gripper="gripper (none heard)"), 0.1)
        assert r.phase is Phase.ABORTED and "no UG_GRIPPER_STATUS" in (r.fsm.abort_reason or "")

    def test_that_a_dry_run_still_refuses_an_unsafe_vehicle(self, mission: Mission, mpc: TrajectoryMpc) -> None:
        r = MissionRunner(mission, mpc=mpc, dry_run=True)
        r.preflight(PreflightReport(True, {"COM_OF_LOSS_T": 5.0, "MPC_THR_HOVER": 0.5}, -1, True), 0.1)
        assert r.phase is Phase.ABORTED and "COM_OF_LOSS_T = 5 s" in (r.fsm.abort_reason or "")


@pytest.fixture(name="flown", scope="module")
def fixture_flown(mission: Mission, mpc: TrajectoryMpc) -> tuple[MissionRunner, list[ev.Command]]:
    return _fly_dry(mission, mpc)


class TestDryRunFlight:
    def test_that_the_dry_run_flies_the_route_to_done(self, flown: tuple[MissionRunner, list[ev.Command]]) -> None:
        r, _ = flown
        assert r.phase is Phase.DONE, r.fsm.abort_reason
        assert [p["name"] for p in r.fsm.phases(r.stats.mission_time_s)] == ROUTE

    def test_that_no_gripper_command_is_ever_emitted(self, flown: tuple[MissionRunner, list[ev.Command]]) -> None:
        _, sent = flown
        assert sent and not [c for c in sent if isinstance(c, GRIPPER_COMMANDS)]

    def test_that_an_unseen_payload_ends_the_look_after_its_wait_not_in_an_abort(
            self, mission: Mission, flown: tuple[MissionRunner, list[ev.Command]]) -> None:
        r, _ = flown
        looked = next(tr for tr in r.fsm.transitions if tr.event == "DryRunLooked")
        state = r.ctx.dry_run
        assert state is not None and state.look is not None and state.arrived_t_s is not None
        assert looked.t_s - state.arrived_t_s == pytest.approx(LOOK_WAIT_S, abs=0.05)  # no camera here
        # the look point is the wet run's (beside the prior), the membrane DRY_LOOK_GAP_M over the payload top
        px, py, top = mission.payload.position_m
        assert math.dist((state.look.x_m, state.look.y_m), (px, py)) < 0.6
        assert state.look.z_m == pytest.approx(top + mission.vehicle.gripper_offset_m + dry_run.DRY_LOOK_GAP_M)
        assert not state.look.confirmed and r.stats.first_detection_t_s is None

    def test_that_the_drop_off_is_hovered_over_at_cruise_altitude(
            self, mission: Mission, flown: tuple[MissionRunner, list[ev.Command]]) -> None:
        r, _ = flown
        state = r.ctx.dry_run
        over = next(tr for tr in r.fsm.transitions if tr.event == "DryRunOverDropoff")
        assert state is not None and state.over_dropoff_t_s is not None
        assert over.t_s - state.over_dropoff_t_s == pytest.approx(dry_run.DRY_DROPOFF_HOVER_S, abs=0.05)
        assert r.stats.released_xy_m is None and not r.stats.grasped


def _summary(*, finished: bool, abort_reason: str | None, dry: bool) -> dict[str, Any]:
    stats = RunStats(released_xy_m=None, contact_forces_n=[2.0, 2.1], payload_mass_kg=0.2, mission_time_s=70.0)
    return flight_summary(stats, [], finished=finished, abort_reason=abort_reason, abort_kind=None, wall_time_s=1.0,
                          log_dir=Path("log"), metrics_source="simulator_truth", link=None, end=None, camera={},
                          dry_run=dry)


class TestDryRunSummary:
    def test_that_a_dry_run_flown_to_the_landing_succeeds_with_nothing_grasped(self) -> None:
        s = _summary(finished=True, abort_reason=None, dry=True)
        assert s["dry_run"] is True and s["success"] is True
        assert s["grasped"] is False and s["delivered"] is False
        assert all(s[k] is None for k in DRY_RUN_NULL)

    def test_that_an_aborted_dry_run_fails(self) -> None:
        s = _summary(finished=False, abort_reason="operator abort", dry=True)
        assert s["dry_run"] is True and s["success"] is False

    def test_that_a_grasp_mission_is_no_dry_run_and_keeps_its_figures(self) -> None:
        s = _summary(finished=True, abort_reason=None, dry=False)
        assert s["dry_run"] is False and s["success"] is False  # nothing released: not delivered
        assert s["contact_force_mean_n"] == pytest.approx(2.05)


class _NoVehicle:
    """A vehicle proxy that must never be asked for anything."""

    def __getattr__(self, name: str) -> Any:
        raise AssertionError(f"the dry run asked the vehicle for {name}")


class TestDryRunIo:
    def test_that_no_grasp_is_parsed_into_the_run_options(self) -> None:
        ns = build_parser().parse_args(["run", "m.yaml", "--no-grasp"])
        assert RunOptions.from_namespace(ns).no_grasp is True
        assert RunOptions.from_namespace(build_parser().parse_args(["run", "m.yaml"])).no_grasp is False

    def test_that_the_executor_of_a_dry_run_drops_gripper_commands(self) -> None:
        executor = CommandExecutor(_NoVehicle(), lambda c, n, r: None, grasp=False)  # type: ignore[arg-type]
        executor.execute([ev.GripperClose(), ev.GripperOpen(), ev.GripperTare()])
        assert not executor.tasks
