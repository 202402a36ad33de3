"""A real lockstep flight whose loop awaits something that never comes ends as `lockstep_stalled`
(issue 27 item 1): a summary naming the wait, HOLD then LAND, exit 1, never a run that hangs for ever."""

from __future__ import annotations

import asyncio
import json
import random
import re
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.cli import build_parser
from gcs.composition import run_main
from gcs.flight import lockstep
from gcs.flight.camera import FlightCamera
from gcs.link.identity import GROUND_STATION

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "tests" / "data" / "missions" / "realtime_short.yaml"

pytestmark = pytest.mark.slow


def test_that_a_wait_without_grants_ends_the_flight_as_lockstep_stalled(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    real_want = FlightCamera.want
    calls = {"n": 0}
    never = asyncio.Event

    async def hanging_want(self: FlightCamera, frames: bool) -> None:
        calls["n"] += 1
        if calls["n"] > 800:  # some 8 s of vehicle time in: airborne
            await never().wait()  # e.g. a request awaiting an answer that only vehicle time would bring
        await real_want(self, frames)

    monkeypatch.setattr(FlightCamera, "want", hanging_want)
    monkeypatch.setattr(lockstep, "LOCKSTEP_STALL_S", 3.0)
    monkeypatch.setattr(lockstep.StallWatch.__init__, "__defaults__", (3.0,))
    log_dir, summary = tmp_path / "log", tmp_path / "s.json"
    args = build_parser().parse_args(["run", str(MISSION), "--log-dir", str(log_dir), "--summary", str(summary),
                                      "--no-plots"])
    rc = run_main(args)
    s = json.loads(summary.read_text())
    assert rc == 1
    assert s["abort_kind"] == "lockstep_stalled"
    assert re.match(r"lockstep stalled: no vehicle time granted for \d+ s of wall time at vehicle time \d+\.\d+ s",
                    s["aborted_reason"]), s["aborted_reason"]
    assert "hanging_want" in s["aborted_reason"]  # the wait is named
    assert s["armed_at_end"] is False  # held, then landed and disarmed, on granted time again
    log = mavutil.mavlink_connection(str(log_dir / "flight.tlog"), dialect="common")
    cmds = []
    while (m := log.recv_match(type="COMMAND_LONG")) is not None:
        if m.get_srcSystem() == GROUND_STATION.system_id:
            cmds.append(m.command)
    assert mavutil.mavlink.MAV_CMD_NAV_LAND in cmds


@pytest.mark.parametrize("pattern_seed", [1, 2])
def test_that_lost_grants_and_echoes_are_resent_and_the_flight_ends(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                    pattern_seed: int) -> None:
    """A fuzz of loss patterns on the lockstep messages themselves (they bypass the simulated link's
    faults, but a real UDP socket may lose them): 5 % of grants never leave, 5 % of echoes never arrive.
    Each is re-sent after the echo time-out; the flight goes on to its end with a summary."""
    rng = random.Random(pattern_seed)
    lost = {"grants": 0, "echoes": 0}
    real_send, real_echo = lockstep.LockstepClock._send, lockstep.LockstepClock._on_echo

    def lossy_send(self: lockstep.LockstepClock, t_us: int) -> None:
        if t_us and rng.random() < 0.05:
            lost["grants"] += 1
            self.last_grant_wall_s = asyncio.get_running_loop().time()  # we did try to send it
            self._conn.release_sends()
            return
        real_send(self, t_us)

    def lossy_echo(self: lockstep.LockstepClock, msg: object) -> None:
        if rng.random() < 0.05:
            lost["echoes"] += 1
            return
        real_echo(self, msg)

    monkeypatch.setattr(lockstep.LockstepClock, "_send", lossy_send)
    monkeypatch.setattr(lockstep.LockstepClock, "_on_echo", lossy_echo)
    monkeypatch.setattr(lockstep.LockstepClock.__init__, "__kwdefaults__", {"echo_timeout_s": 0.05, "retries": 20})
    log_dir, summary = tmp_path / "log", tmp_path / "s.json"
    args = build_parser().parse_args(["run", str(MISSION), "--log-dir", str(log_dir), "--summary", str(summary),
                                      "--no-plots", "--seed", str(pattern_seed)])
    rc = run_main(args)
    s = json.loads(summary.read_text())
    assert lost["grants"] > 20 and lost["echoes"] > 20  # the pattern did hit both directions
    assert s["abort_kind"] is None and rc == 0, s["aborted_reason"]
    assert s["success"] is True
