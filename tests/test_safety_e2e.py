"""Issue 13 item 1 end to end: an exception from the MPC solve in flight, on the bundled simulator (lockstep).

`aerograsp run` is driven in-process (the CLI's parser and composition root) with `TrajectoryMpc.solve`
patched to raise once the vehicle is approaching. The safety supervisor must stop the setpoints,
command HOLD then LAND, finish the log and exit 1 with abort_kind internal_error. Slow: a real flight.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.cli import build_parser
from gcs.composition import run_main
from gcs.link.identity import GROUND_STATION
from gcs.mpc import TrajectoryMpc

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "tests" / "data" / "missions" / "realtime_short.yaml"

pytestmark = pytest.mark.slow


def test_that_an_mpc_exception_in_flight_holds_then_lands_and_exits_1(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    real_solve = TrajectoryMpc.solve
    calls = {"n": 0}

    def failing_solve(self: TrajectoryMpc, x0: Any, params: Any, t_s: float) -> Any:
        calls["n"] += 1
        if calls["n"] > 10:  # a few solves into the approach
            msg = "injected: NaN in the MPC parameter vector"
            raise ValueError(msg)
        return real_solve(self, x0, params, t_s)

    monkeypatch.setattr(TrajectoryMpc, "solve", failing_solve)
    log_dir, summary = tmp_path / "log", tmp_path / "s.json"
    args = build_parser().parse_args(["run", str(MISSION), "--log-dir", str(log_dir), "--summary", str(summary),
                                      "--no-plots"])
    rc = run_main(args)
    s = json.loads(summary.read_text())
    assert rc == 1
    assert s["abort_kind"] == "internal_error"
    assert s["aborted_reason"].startswith("internal error: ValueError in phase approach: injected")
    assert [p["name"] for p in s["phases"]][-2:] == ["abort_land", "aborted"]
    assert s["armed_at_end"] is False  # held, then landed and disarmed
    # the tlog: after the fault no setpoint, a HOLD request (DO_SET_MODE AUTO.LOITER), then NAV_LAND
    log = mavutil.mavlink_connection(str(log_dir / "flight.tlog"), dialect="common")
    out = []
    while (m := log.recv_match()) is not None:
        if m.get_srcSystem() == GROUND_STATION.system_id and m.get_type() in ("COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED"):
            out.append(m)
    cmds = [m for m in out if m.get_type() == "COMMAND_LONG"]
    i_hold = next(i for i, m in enumerate(out) if m.get_type() == "COMMAND_LONG"
                  and m.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE and int(m.param3) == 3)
    assert not [m for m in out[i_hold:] if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    lands = [m for m in cmds if m.command == mavutil.mavlink.MAV_CMD_NAV_LAND]
    assert lands and lands[0]._timestamp - out[i_hold]._timestamp >= 0.0
    assert (log_dir / "signals.csv").stat().st_size > 0


def test_that_a_failure_in_the_io_layer_still_holds_then_lands(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gcs.flight.executor import CommandExecutor

    real_execute = CommandExecutor.execute
    calls = {"n": 0}

    def failing_execute(self: CommandExecutor, commands: Any) -> None:
        calls["n"] += 1
        if calls["n"] > 600:  # some 6 s of vehicle time into the flight
            msg = "injected: socket buffer gone"
            raise OSError(msg)
        real_execute(self, commands)

    monkeypatch.setattr(CommandExecutor, "execute", failing_execute)
    log_dir, summary = tmp_path / "log", tmp_path / "s.json"
    args = build_parser().parse_args(["run", str(MISSION), "--log-dir", str(log_dir), "--summary", str(summary),
                                      "--no-plots"])
    rc = run_main(args)
    s = json.loads(summary.read_text())
    assert rc == 1
    assert s["abort_kind"] == "internal_error" and "OSError in the control loop" in s["aborted_reason"]
    log = mavutil.mavlink_connection(str(log_dir / "flight.tlog"), dialect="common")
    cmds = []
    while (m := log.recv_match(type="COMMAND_LONG")) is not None:
        if m.get_srcSystem() == GROUND_STATION.system_id:
            cmds.append(m)
    hold = [i for i, m in enumerate(cmds) if m.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE and m.param3 == 3]
    assert hold, "no HOLD (AUTO.LOITER) requested"
    assert mavutil.mavlink.MAV_CMD_NAV_LAND in [m.command for m in cmds[hold[0]:]]
