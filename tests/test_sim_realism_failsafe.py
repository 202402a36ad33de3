"""sim.realism pilot and PX4 failsafes (issue 12 item 5): the autopilot over a real Simulation, sans-IO."""

from __future__ import annotations

from typing import Any

import pytest

from aerocommon.px4 import Px4Mode
from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import SimConfig
from hil_sim.px4.autopilot import Autopilot, AutopilotConfig
from hil_sim.px4.flight_stack import TrajectorySetpoint
from hil_sim.px4.vehicle import px4_simulation
from mavlink_dialect import jamming_gripper as mav

GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)


class Flight:
    """Arms in OFFBOARD (a position setpoint 2 m up streamed at 20 Hz) and records modes and texts."""

    def __init__(self, pilot: dict[str, Any] | None = None, params: dict[str, float] | None = None,
                 battery_s: float = 1200.0, preset: str = "px4", seed: int = 0, world: dict[str, Any] | None = None
                 ) -> None:
        realism = RealismConfig.model_validate({"preset": preset, "pilot": pilot or {}})
        cfg = SimConfig.model_validate({"realism": realism, "payload": {"enabled": False}, "world": world or {}})
        self.sim = px4_simulation(cfg, seed, egl=False)
        self.ap = Autopilot(self.sim, AutopilotConfig(params=params or {}, battery_capacity_s=battery_s))
        self.texts: list[str] = []
        self.modes: list[tuple[float, Px4Mode]] = []
        self.offboard_stream = True
        self.heartbeats = True

    def close(self) -> None:
        self.sim.close()

    def run(self, duration_s: float) -> None:
        ap = self.ap
        for k in range(round(duration_s * 100)):
            self.sim.step_for(0.01)
            t = self.sim.t_s
            if k % 5 == 0 and self.offboard_stream:
                ap.commander.offboard_setpoint(t, TrajectorySetpoint.position((0.0, 0.0, 2.0), 0.0))
            if k % 100 == 0 and self.heartbeats:
                ap.handle(GCS.heartbeat_encode(6, 8, 0, 0, 4, 3))
            ap.tick()
            if not self.modes or self.modes[-1][1] is not ap.commander.mode:
                self.modes.append((t, ap.commander.mode))
            for m in (o.msg for o in ap.drain()):
                if m.get_type() == "STATUSTEXT":
                    self.texts.append(m.text)

    def start(self) -> None:
        self.run(0.5)
        c, t = self.ap.commander, self.sim.t_s
        assert c.set_mode(t, Px4Mode.OFFBOARD).accepted and c.arm(t).accepted  # the next tick arms the flight stack
        self.run(3.0)

    def mode_at(self, t_s: float) -> Px4Mode:
        return [m for t, m in self.modes if t <= t_s][-1]


@pytest.fixture
def flight():  # type: ignore[no-untyped-def]
    made: list[Flight] = []

    def make(**kw: Any) -> Flight:
        f = Flight(**kw)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()


def test_that_a_scripted_takeover_switches_to_the_pilots_mode(flight) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"script": [{"t_s": 5.0, "action": "posctl"}]})
    f.start()
    f.run(3.0)
    assert f.mode_at(4.9) is Px4Mode.OFFBOARD and f.mode_at(7.0) is Px4Mode.POSCTL
    assert "Pilot took over: POSCTL" in f.texts
    assert f.sim.truth().position_m[2] == pytest.approx(2.0, abs=0.3)  # centred sticks: position hold


def test_that_a_takeover_on_an_event_follows_the_event(flight) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"script": [{"on_event": "offboard", "after_s": 2.0, "action": "altctl"}]})
    f.start()  # OFFBOARD from t = 0.5 s
    f.run(1.0)
    assert f.mode_at(2.4) is Px4Mode.OFFBOARD and f.mode_at(4.5) is Px4Mode.ALTCTL
    assert "Pilot took over: ALTCTL" in f.texts


def test_that_a_script_action_needs_exactly_one_trigger() -> None:
    with pytest.raises(ValueError, match="exactly one of t_s or on_event"):
        RealismConfig.model_validate({"pilot": {"script": [{"action": "posctl"}]}})


@pytest.mark.parametrize(("params", "expect"), [({}, Px4Mode.AUTO_RTL), ({"NAV_RCL_ACT": 3}, Px4Mode.AUTO_LAND),
                                                ({"NAV_RCL_ACT": 1}, Px4Mode.AUTO_LOITER)])
def test_that_rc_loss_holds_then_takes_nav_rcl_act_after_com_fail_act_t(flight, params, expect) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"script": [{"t_s": 5.0, "action": "rc_loss"}]}, params=params)
    f.start()
    f.run(7.0)
    assert f.mode_at(5.2) is Px4Mode.AUTO_LOITER  # COM_RC_LOSS_T 0.5 s, then hold for COM_FAIL_ACT_T 5 s
    assert f.mode_at(11.5) is expect
    assert any(t.startswith("Failsafe: manual control lost") for t in f.texts), f.texts


def test_that_com_rcl_except_keeps_offboard_on_rc_loss(flight) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"script": [{"t_s": 5.0, "action": "rc_loss"}]}, params={"COM_RCL_EXCEPT": 4})
    f.start()
    f.run(4.0)
    assert f.ap.commander.mode is Px4Mode.OFFBOARD
    assert any("ignored in OFFBOARD" in t for t in f.texts)


@pytest.mark.parametrize(("rc", "expect"), [(True, Px4Mode.POSCTL), (False, Px4Mode.AUTO_RTL)])
def test_that_offboard_loss_follows_com_obl_rc_act_and_falls_back_without_rc(flight, rc, expect) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"rc_present": rc})
    f.start()
    f.offboard_stream = False
    f.run(2.0)
    assert f.ap.commander.mode is expect  # COM_OBL_RC_ACT 0 = Position mode; no RC -> NAV_RCL_ACT (Return)


@pytest.mark.parametrize(("act", "expect"), [(0, Px4Mode.OFFBOARD), (3, Px4Mode.AUTO_LAND)])
def test_that_data_link_loss_follows_nav_dll_act_after_com_dl_loss_t(flight, act, expect) -> None:  # type: ignore[no-untyped-def]
    f = flight(params={"NAV_DLL_ACT": act, "COM_DL_LOSS_T": 5.0, "COM_FAIL_ACT_T": 1.0})
    f.start()
    f.heartbeats = False
    f.run(4.0)
    assert f.ap.commander.mode is Px4Mode.OFFBOARD  # within COM_DL_LOSS_T
    f.run(4.0)
    assert f.ap.commander.mode is expect
    assert any(t.startswith("Data link lost") or t.startswith("Failsafe: data link lost") for t in f.texts), f.texts


def test_that_battery_thresholds_warn_and_com_low_bat_act_lands(flight) -> None:  # type: ignore[no-untyped-def]
    f = flight(params={"COM_LOW_BAT_ACT": 2}, battery_s=12.0)
    f.start()
    f.run(8.5)  # 100 % -> 7 % over 11.2 armed seconds
    assert any(t.startswith("Low battery level") for t in f.texts)
    assert any(t.startswith("Critical battery level") for t in f.texts)
    assert f.ap.commander.mode is Px4Mode.AUTO_LAND


def test_that_failsafe_params_are_offered_only_with_the_pilot_model_and_the_parameter_file_applies() -> None:
    ideal = RealismConfig(preset="ideal")
    with px4_simulation(SimConfig(realism=ideal, payload={"enabled": False}), egl=False) as sim:  # type: ignore[arg-type]
        names = {s.name for s in Autopilot(sim).param_specs}
    assert "NAV_DLL_ACT" not in names and "COM_OBL_RC_ACT" in names  # ideal: as before issue 12
    realism = RealismConfig.model_validate({"preset": "px4", "params": {"NAV_DLL_ACT": 2}})
    with px4_simulation(SimConfig(realism=realism, payload={"enabled": False}), egl=False) as sim:  # type: ignore[arg-type]
        ap = Autopilot(sim)
        assert ap.commander.params["NAV_DLL_ACT"] == 2 and ap.commander.params["NAV_RCL_ACT"] == 2  # PX4 default
        ap.handle(GCS.param_request_read_encode(1, 1, b"NAV_DLL_ACT", -1))
        pv = [o.msg for o in ap.drain() if o.msg.get_type() == "PARAM_VALUE"]
        assert pv and pv[0].param_id == "NAV_DLL_ACT"
    bad = RealismConfig.model_validate({"preset": "px4", "params": {"NAV_BOGUS": 1}})
    with px4_simulation(SimConfig(realism=bad, payload={"enabled": False}), egl=False) as sim:  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="NAV_BOGUS"):
            Autopilot(sim)


def test_that_payload_attached_on_the_wire_is_the_grippers_own_load_cell_judgement() -> None:
    realism = RealismConfig(preset="px4")
    with px4_simulation(SimConfig(realism=realism, payload={"enabled": False}), egl=False) as sim:  # type: ignore[arg-type]
        ap = Autopilot(sim)
        sim.gripper_command(True)
        assert ap.realism.gripper_wire(-1.0, 0.0, False)[1] is True  # 1 N hanging after a close
        assert ap.realism.gripper_wire(-0.2, 0.0, True)[1] is False  # the truth says held; the gripper cannot know
        sim.gripper_command(False)
        assert ap.realism.gripper_wire(-1.0, 1.0, True)[1] is False  # open: nothing is held


def test_that_scripted_sticks_fly_the_vehicle_in_posctl_and_release_holds(flight) -> None:  # type: ignore[no-untyped-def]
    script = [{"t_s": 4.0, "action": "posctl"}, {"t_s": 4.5, "action": "sticks", "sticks": (0.2, 0.0, 0.0, 0.0)},
              {"t_s": 6.5, "action": "sticks"}]
    f = flight(pilot={"script": script})
    f.start()
    x0 = f.sim.truth().position_m[0]
    f.run(3.5)  # to t = 7 s: 2 s forward at 2 m/s (heading +x), then released
    x1 = f.sim.truth().position_m[0]
    f.run(2.0)
    x2 = f.sim.truth().position_m[0]
    assert x1 - x0 > 2.0
    assert abs(x2 - x1) < 0.6 and f.ap.commander.mode is Px4Mode.POSCTL  # position lock after release


def test_that_a_joystick_is_manual_control_and_its_loss_is_rc_loss(flight) -> None:  # type: ignore[no-untyped-def]
    f = flight(pilot={"rc_present": False}, params={"NAV_RCL_ACT": 3, "COM_FAIL_ACT_T": 0.0})
    f.start()
    for _ in range(10):
        f.ap.handle(GCS.manual_control_encode(1, 0, 0, 500, 0, 0))
        f.run(0.1)
    assert f.ap.failsafes is not None and f.ap.failsafes.rc_present(f.sim.t_s)
    f.run(1.0)  # the joystick stopped: lost after COM_RC_LOSS_T (0.5 s)
    assert f.ap.commander.mode is Px4Mode.AUTO_LAND
    assert any(t.startswith("Failsafe: manual control lost") for t in f.texts), f.texts


def test_that_odometry_streams_at_px4s_rate_and_counts_an_estimator_reset() -> None:
    realism = RealismConfig.model_validate(
        {"preset": "px4", "estimator": {"resets": [{"t_s": 1.0, "jump_m": (0.4, 0.0, 0.0)}]}})
    with px4_simulation(SimConfig(realism=realism, payload={"enabled": False}), egl=False) as sim:  # type: ignore[arg-type]
        ap = Autopilot(sim)
        odo, lpn = [], []
        for _ in range(200):  # 2 s at rest
            sim.step_for(0.01)
            ap.tick()
            for m in (o.msg for o in ap.drain()):
                if m.get_type() == "ODOMETRY":
                    odo.append(m)
                elif m.get_type() == "LOCAL_POSITION_NED":
                    lpn.append(m)
    assert 0.8 * 60 <= len(odo) <= 1.2 * 60  # PX4's onboard default, 30 Hz
    assert odo[0].frame_id == mav.MAV_FRAME_LOCAL_NED and odo[0].child_frame_id == mav.MAV_FRAME_BODY_FRD
    before = [m for m in odo if m.time_usec < 0.9e6]
    after = [m for m in odo if m.time_usec > 1.2e6]
    assert {m.reset_counter for m in before} == {0} and {m.reset_counter for m in after} == {1}
    # ENU +x is NED east: the estimate jumps 0.4 m east, and ODOMETRY's pose is LOCAL_POSITION_NED's
    jump = sum(m.y for m in after) / len(after) - sum(m.y for m in before) / len(before)
    assert jump == pytest.approx(0.4, abs=0.05)
    assert abs(lpn[-1].y - odo[-1].y) < 0.1
