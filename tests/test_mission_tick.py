"""The one-way tick (issue 21): `TickInputs` -> `SafetySupervisor.tick` -> `TickOutput` -> executor and observers.

The real runner (MPC, force controller) is driven by hand as in tests/test_safety_supervisor.py; the
executor runs on an in-memory link, the observers on a temporary log directory.
"""

from __future__ import annotations

import asyncio
import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aerocommon import frames
from gcs.autopilot import FlightMode
from gcs.flight.camera import FlightCamera
from gcs.flight.executor import CommandExecutor
from gcs.flight.options import RunOptions
from gcs.flight.outputs import FlightOutputs
from gcs.flightlog.signals import SignalWriter
from gcs.link import MavConnection
from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_enu_msg
from gcs.link.testing import MemoryLink
from gcs.mission import load_mission
from gcs.mpc import TrajectoryMpc
from gcs.planner import events as ev
from gcs.planner.abort import AbortKind
from gcs.planner.build import mpc_config
from gcs.planner.fsm import Phase
from gcs.planner.observation import Observation, PreflightReport
from gcs.planner.phase_state import LookPoint
from gcs.planner.runner import MissionRunner
from gcs.planner.supervisor import InputCheck, SafetySupervisor
from gcs.planner.tick import StreamStamps, TickInputs, TickOutput
from gcs.vehicle.proxy import Vehicle
from mavlink_dialect.codec import dialect

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"
GOOD = {"COM_OF_LOSS_T": 1.0, "MPC_THR_HOVER": 0.5}
EXT = FlightMode.EXTERNAL


@pytest.fixture(name="mission", scope="module")
def fixture_mission():  # type: ignore[no-untyped-def]
    return load_mission(SHORT)


@pytest.fixture(name="mpc", scope="module")
def fixture_mpc(mission):  # type: ignore[no-untyped-def]
    return TrajectoryMpc(mpc_config(mission))


def _obs(t: float, pos=(0.0, 0.0, 1.2), mode: FlightMode = EXT, armed: bool = True) -> Observation:  # type: ignore[no-untyped-def]
    return Observation(t_s=t, position_m=pos, velocity_m_s=(0.0, 0.0, 0.0), q_wxyz=(1.0, 0.0, 0.0, 0.0),
                       yaw_rad=0.0, mode=mode, armed=armed, gripper_state=0, force_n=0.0, force_t_s=t)


def _inputs(t: float, frames_: tuple[Any, ...] = (), **kw: Any) -> TickInputs:
    return TickInputs(_obs(t, **kw), StreamStamps(t, t, t, t), frames_)


def _approaching(mission, mpc) -> tuple[MissionRunner, SafetySupervisor]:  # type: ignore[no-untyped-def]
    r = MissionRunner(mission, mpc=mpc)
    sup = SafetySupervisor(r, InputCheck(camera=False))
    r.preflight(PreflightReport(True, GOOD, 0, True), 0.0)
    sup.tick(_inputs(0.0, mode=FlightMode.HOLD, armed=False))
    sup.tick(_inputs(1.0))
    assert r.phase is Phase.APPROACH
    return r, sup


class TestTickOutput:
    def test_that_a_tick_carries_commands_row_and_the_mpc_prediction_as_values(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        _, sup = _approaching(mission, mpc)
        out = sup.tick(_inputs(1.01))
        assert isinstance(out, TickOutput) and out.phase is Phase.APPROACH and not out.done
        assert [type(c) for c in out.commands] == [ev.VelocitySetpoint]
        assert out.row is not None and out.row["phase"] == "approach" and out.row["t_s"] == 1.01
        assert out.row["cmd_vx_m_s"] == out.commands[0].velocity_m_s[0]  # type: ignore[union-attr]
        assert out.mpc is not None and out.mpc.t_s == 1.01  # it solved in this tick: its prediction comes along
        assert out.mpc.states.shape == (mission.mpc.horizon + 1, 8)
        assert out.perceived is not None and out.perceived.t_s == 1.01  # the pose perception was fed
        later = sup.tick(_inputs(1.02))  # inside the MPC's period: no new solve, no prediction to show
        assert later.mpc is None and later.row is not None and later.wants_frames

    def test_that_the_planner_says_when_it_wants_frames(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r, _ = _approaching(mission, mpc)
        assert r.wants_frames  # approaching: the payload can be in view
        r.fsm.phase = Phase.DESCEND  # test set-up: the phase under test
        assert not r.wants_frames  # above the payload: not in view
        r.descent.look = LookPoint(1.0, 2.0)
        assert r.wants_frames  # the look hover beside it, before the final descent
        r.fsm.phase, r.descent.look = Phase.LIFT, None
        assert not r.wants_frames

    def test_that_a_failing_perception_is_a_fault_of_that_tick(self, mission, mpc) -> None:  # type: ignore[no-untyped-def]
        r, sup = _approaching(mission, mpc)
        out = sup.tick(_inputs(1.01, frames_=(object(),)))  # not a frame: perception raises on it
        assert r.fsm.abort_kind is AbortKind.INTERNAL_ERROR
        assert (r.fsm.abort_reason or "").startswith("internal error: task perception died: AttributeError")
        assert out.frames == () and ev.Hold() in out.commands
        assert not [c for c in out.commands if isinstance(c, ev.VelocitySetpoint | ev.AttitudeThrustSetpoint)]

    @pytest.mark.parametrize(("event", "yielded"), [(ev.LinkLost(1.5, 3.0), False),
                                                    (ev.PilotTakeover(1.5, "POSITION"), True)])
    def test_that_an_ended_mission_ticks_without_a_row_and_says_whether_it_yielded(  # type: ignore[no-untyped-def]
            self, mission, mpc, event: ev.Event, yielded: bool) -> None:
        _, sup = _approaching(mission, mpc)
        sup.handle(event)
        out = sup.tick(_inputs(1.6))
        assert out.done and out.commands == [] and out.row is None
        assert out.yielded is yielded


class TestExecutor:
    def test_that_setpoints_go_through_the_vehicle_byte_identical_to_the_direct_messages(self) -> None:
        velocity = ev.VelocitySetpoint((1.0, -2.0, 0.3), 0.25)
        attitude = ev.AttitudeThrustSetpoint(yaw_rad=0.4, thrust_n=30.0, thrust_normalized=1.3, roll_rad=0.05,
                                             pitch_rad=-0.1)

        async def run() -> tuple[list[bytes], list[bytes]]:
            a, _ = MemoryLink.pair()
            b, _ = MemoryLink.pair()
            conn_a = MavConnection(a, heartbeat_rate_hz=None, peer_timeout_s=None)
            conn_b = MavConnection(b, heartbeat_rate_hz=None, peer_timeout_s=None)
            vehicle = Vehicle(conn_a)
            mav = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
            conn_a.feed(mav.local_position_ned_encode(12345, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0).pack(mav))
            assert vehicle.state.t_s == pytest.approx(12.345)
            CommandExecutor(vehicle, lambda *_: None).execute([velocity, attitude])
            # what the executor sent before the one setpoint path: the link's messages straight on the wire
            q = frames.quat_from_euler(0.05, -0.1, 0.4)
            conn_b.send(velocity_enu_msg(conn_b.mav, Target(1, 1), 12345, (1.0, -2.0, 0.3), yaw_rate_rad_s=0.25))
            conn_b.send(attitude_thrust_msg(conn_b.mav, Target(1, 1), 12345, q, 1.0))  # thrust clamped to [0, 1]
            return a.sent, b.sent

        via_vehicle, direct = asyncio.run(run())
        assert len(via_vehicle) == 2 and via_vehicle == direct


class _View:
    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.mpcs: list[float] = []

    def row(self, row: Any, abort_reason: str | None = None) -> None:
        self.rows.append(dict(row))

    def frame(self, frame: Any, records: Any = ()) -> None:  # pragma: no cover - no frames here
        raise AssertionError

    def mpc(self, t_s: float, predicted_states: Any) -> None:
        self.mpcs.append(t_s)

    def preflight(self, report: Any, verdict: str | None = None) -> None:  # pragma: no cover
        raise AssertionError


def test_that_the_observers_write_the_tick_they_are_given(mission, mpc, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _, sup = _approaching(mission, mpc)
    camera = FlightCamera(mission, RunOptions(mission=SHORT, camera="none").camera, tmp_path)
    outputs = FlightOutputs(SignalWriter(tmp_path / "signals.csv"), camera)
    view = _View()
    outputs.view = view
    ticks = [sup.tick(_inputs(1.01 + 0.01 * k)) for k in range(3)]
    for out in ticks:
        outputs.write(out)
    outputs.close()
    with (tmp_path / "signals.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["t_s"]) for r in rows] == [1.01, 1.02, 1.03] and {r["phase"] for r in rows} == {"approach"}
    assert [r["t_s"] for r in view.rows] == [1.01, 1.02, 1.03]
    assert view.mpcs == [t.mpc.t_s for t in ticks if t.mpc is not None] == [1.01]
    assert not (tmp_path / "detections.csv").exists()  # no camera: no detection log
    assert all(math.isfinite(float(r["cmd_vx_m_s"])) for r in rows) and np.isfinite(ticks[0].mpc.states).all()  # type: ignore[union-attr]
