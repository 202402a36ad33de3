"""Sans-IO units of the simulator's MAVLink face: commander rules, setpoint conversion, clock, faults.

Driven by explicit vehicle/wall times; no sockets, no sleeps.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from aerocommon.px4 import Px4Mode
from hil_sim.config.sim import FaultsConfig
from hil_sim.px4.commander import Commander, CommanderInput
from hil_sim.px4.flight_stack import IdleSetpoint, TrajectorySetpoint
from hil_sim.px4.setpoint_decoding import SetpointRejected, convert_attitude_target, convert_position_target
from hil_sim.server.clock import SimClock
from hil_sim.server.faults import LinkFaults

ACCEPTED, TEMP_REJECTED = 0, 1
NAN = float("nan")
GROUND = CommanderInput((0.0, 0.0, 0.07), (0.0, 0.0, 0.0), 0.0, 0.0, True)
AIR = CommanderInput((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.0, 0.0, False)
VEL = TrajectorySetpoint.velocity((0.0, 0.0, 1.0))


class TestPx4Modes:
    @pytest.mark.parametrize(("mode", "value"), [
        (Px4Mode.POSCTL, 196608), (Px4Mode.OFFBOARD, 393216), (Px4Mode.AUTO_TAKEOFF, 33816576),
        (Px4Mode.AUTO_LOITER, 50593792), (Px4Mode.AUTO_RTL, 84148224), (Px4Mode.AUTO_LAND, 100925440),
    ])
    def test_that_custom_mode_matches_px4_custom_mode_h(self, mode: Px4Mode, value: int) -> None:
        assert mode.custom_mode == value
        assert Px4Mode.from_main_sub(*mode.value) is mode

    def test_that_an_unknown_auto_sub_mode_is_none(self) -> None:
        assert Px4Mode.from_main_sub(4, 42) is None and Px4Mode.from_main_sub(99, 0) is None


class TestCommander:
    def test_that_arming_is_denied_in_the_air_with_a_reason_unless_forced(self) -> None:
        c = Commander()
        c.update(0.0, AIR)
        out = c.arm(0.0)
        assert out.result == TEMP_REJECTED and "not landed" in out.reason
        assert c.arm(0.0, force=True).accepted and c.armed

    def test_that_disarm_in_the_air_is_denied(self) -> None:
        c = Commander()
        c.update(0.0, GROUND)
        assert c.arm(0.0).accepted
        c.update(0.1, AIR)
        assert c.disarm(0.1).result == TEMP_REJECTED and c.armed
        assert c.disarm(0.1, force=True).accepted and not c.armed

    def test_that_offboard_needs_a_setpoint_younger_than_com_of_loss_t(self) -> None:
        c = Commander()
        c.update(0.0, GROUND)
        assert c.set_mode(0.0, Px4Mode.OFFBOARD).result == TEMP_REJECTED  # no setpoint yet
        c.offboard_setpoint(0.0, VEL)
        assert c.set_mode(0.1, Px4Mode.OFFBOARD).accepted  # PX4 tests the signal, not a rate
        c2 = Commander()
        c2.update(0.0, GROUND)
        c2.offboard_setpoint(0.0, VEL)
        c2.offboard_setpoint(0.3, VEL)
        assert c2.set_mode(1.5, Px4Mode.OFFBOARD).result == TEMP_REJECTED  # stale (> COM_OF_LOSS_T)

    @pytest.mark.parametrize(("action", "mode", "armed"), [
        (0, Px4Mode.AUTO_LOITER, True), (5, Px4Mode.AUTO_LOITER, True), (3, Px4Mode.AUTO_RTL, True),
        (4, Px4Mode.AUTO_LAND, True), (7, Px4Mode.AUTO_LOITER, False),
    ])
    def test_that_offboard_loss_applies_com_obl_rc_act_after_com_of_loss_t(
            self, action: int, mode: Px4Mode, armed: bool) -> None:
        c = Commander()
        c.set_param("COM_OBL_RC_ACT", action)
        c.set_param("COM_OF_LOSS_T", 0.5)
        c.update(0.0, GROUND)
        for k in range(5):
            c.offboard_setpoint(0.1 * k, VEL)
        assert c.set_mode(0.4, Px4Mode.OFFBOARD).accepted and c.arm(0.4).accepted
        c.update(0.89, AIR)
        assert c.mode is Px4Mode.OFFBOARD
        c.update(0.91, AIR)  # newest setpoint at 0.4 s + 0.5 s
        assert c.mode is mode and c.armed is armed
        assert any("offboard" in e.lower() for e in c.pop_events())

    def test_that_auto_disarm_follows_com_disarm_land_and_prflt(self) -> None:
        c = Commander()
        c.update(0.0, GROUND)
        assert c.arm(0.0).accepted
        c.update(9.9, GROUND)
        assert c.armed
        c.update(10.0, GROUND)  # COM_DISARM_PRFLT = 10 s without takeoff
        assert not c.armed
        c.update(10.1, GROUND)
        assert c.arm(10.1).accepted
        c.update(11.0, AIR)
        c.land(11.0)
        c.update(12.0, GROUND)
        c.update(13.9, GROUND)
        assert c.armed
        c.update(14.0, GROUND)  # COM_DISARM_LAND = 2 s after touchdown
        assert not c.armed and isinstance(c.update(14.1, GROUND), IdleSetpoint)

    def test_that_takeoff_climbs_at_mpc_tko_speed_to_mis_takeoff_alt_then_holds(self) -> None:
        c = Commander()
        c.update(0.0, GROUND)
        assert c.takeoff(0.0, None).result == TEMP_REJECTED  # disarmed
        assert c.arm(0.0).accepted and c.takeoff(0.0, None).accepted
        sp = c.update(0.1, GROUND)
        assert sp.velocity_m_s[2] == pytest.approx(1.5) and math.isnan(sp.position_m[2])
        sp = c.update(3.0, CommanderInput((0.0, 0.0, 2.5), (0, 0, 0), 0.0, 0.0, False))
        assert c.mode is Px4Mode.AUTO_LOITER and sp.position_m[2] == pytest.approx(0.07 + 2.5)

    def test_that_params_are_clamped_and_read_only_ones_refused(self) -> None:
        c = Commander()
        assert c.set_param("COM_OF_LOSS_T", 100.0) == 60.0
        assert c.set_param("COM_OBL_RC_ACT", 3.6) == 4.0
        with pytest.raises(ValueError, match="MAV_SYS_ID"):
            c.set_param("MAV_SYS_ID", 2)
        with pytest.raises(ValueError, match="finite"):
            c.set_param("MIS_TAKEOFF_ALT", NAN)
        with pytest.raises(KeyError):
            c.set_param("NOPE", 1)


def _pt(frame: int, mask: int, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), yaw=0.0, yaw_rate=0.0) -> SimpleNamespace:
    return SimpleNamespace(coordinate_frame=frame, type_mask=mask, x=pos[0], y=pos[1], z=pos[2],
                           vx=vel[0], vy=vel[1], vz=vel[2], yaw=yaw, yaw_rate=yaw_rate)


VEL_RATE, VEL_YAW, POS_YAW = 0x05C7, 0x09C7, 0x09F8


class TestSetpointConversion:
    @pytest.mark.parametrize(("yaw_enu", "body", "enu"), [
        (0.0, (1, 0, 0), (1, 0, 0)),             # facing east, forward = east
        (math.pi / 2, (1, 0, 0), (0, 1, 0)),     # facing north, forward = north
        (0.0, (0, 1, 0), (0, -1, 0)),            # facing east, right = south
        (math.pi / 2, (0, 1, 0), (1, 0, 0)),     # facing north, right = east
        (0.3, (0, 0, 1), (0, 0, -1)),            # down is world down, whatever the heading
    ])
    def test_that_body_ned_velocity_is_rotated_by_the_heading(self, yaw_enu, body, enu) -> None:
        sp = convert_position_target(_pt(8, VEL_RATE, vel=body, yaw_rate=0.5), yaw_enu)
        assert sp.velocity_m_s == pytest.approx(enu, abs=1e-9)
        assert sp.yaw_rate_rad_s == pytest.approx(-0.5)  # NED clockwise -> ENU counter-clockwise
        assert math.isnan(sp.yaw_rad) and math.isnan(sp.position_m[0])

    def test_that_local_ned_velocity_and_yaw_convert_to_enu(self) -> None:
        sp = convert_position_target(_pt(1, VEL_YAW, vel=(1.0, 2.0, -0.5), yaw=0.0), 1.0)
        assert sp.velocity_m_s == pytest.approx((2.0, 1.0, 0.5))
        assert sp.yaw_rad == pytest.approx(math.pi / 2) and math.isnan(sp.yaw_rate_rad_s)

    def test_that_local_ned_position_converts_to_enu(self) -> None:
        sp = convert_position_target(_pt(1, POS_YAW, pos=(1.0, 2.0, -3.0), yaw=math.pi / 2), 0.0)
        assert sp.position_m == pytest.approx((2.0, 1.0, 3.0))
        assert sp.yaw_rad == pytest.approx(0.0, abs=1e-12)

    @pytest.mark.parametrize(("msg", "match"), [
        (_pt(9, VEL_RATE), "frame 9 unsupported"),
        (_pt(7, VEL_RATE), "frame 7 unsupported"),
        (_pt(8, POS_YAW), "position not allowed"),
        (_pt(1, 0x0FFF), "type_mask"),
        (_pt(1, VEL_RATE, vel=(30.0, 0.0, 0.0)), "out of range"),
        (_pt(1, VEL_RATE, vel=(NAN, 0.0, 0.0)), "out of range"),
        (_pt(1, VEL_RATE, yaw_rate=math.inf), "yaw rate"),
        (_pt(1, POS_YAW, pos=(1e6, 0.0, 0.0)), "position"),
    ])
    def test_that_bad_setpoints_are_rejected_with_a_reason(self, msg, match: str) -> None:
        with pytest.raises(SetpointRejected, match=match):
            convert_position_target(msg, 0.0)

    def test_that_attitude_target_converts_ned_frd_to_enu_flu(self) -> None:
        msg = SimpleNamespace(type_mask=0b0000_0111, q=[1.0, 0.0, 0.0, 0.0], thrust=0.5)
        sp = convert_attitude_target(msg)  # level, heading north
        w, x, y, z = sp.q_wxyz
        assert math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) == pytest.approx(math.pi / 2)
        assert sp.thrust_norm == 0.5

    @pytest.mark.parametrize(("mask", "q", "thrust", "match"), [
        (0b1000_0111, [1, 0, 0, 0], 0.5, "type_mask"),
        (0b0000_0111, [2, 0, 0, 0], 0.5, "unit quaternion"),
        (0b0000_0111, [1, 0, 0, 0], 1.2, "thrust"),
    ])
    def test_that_bad_attitude_targets_are_rejected(self, mask, q, thrust, match) -> None:
        with pytest.raises(SetpointRejected, match=match):
            convert_attitude_target(SimpleNamespace(type_mask=mask, q=q, thrust=thrust))


class TestSimClock:
    def test_that_real_time_follows_the_wall_clock_times_speed(self) -> None:
        c = SimClock(speed=2.0)
        assert c.target_s(0.0, 100.0) == 0.0
        assert c.target_s(0.0, 100.1) == pytest.approx(0.2)
        assert c.wall_at(1.0) == pytest.approx(100.5)

    def test_that_a_slow_machine_slips_instead_of_bursting(self) -> None:
        c = SimClock(speed=1.0, max_lag_s=0.25)
        c.target_s(0.0, 0.0)
        assert c.target_s(0.0, 1.0) == 0.0 and c.overruns == 1  # re-anchored at the present
        assert c.target_s(0.0, 1.1) == pytest.approx(0.1)

    def test_that_lockstep_grants_bound_time_and_echo_once(self) -> None:
        dt = 0.002
        c = SimClock(lockstep=True)
        assert c.target_s(0.0, 5.0) == 0.0 and c.take_echo(0.0, dt) is None
        c.grant(20_000, 0.0, 5.0)
        assert c.target_s(0.0, 99.0) == pytest.approx(0.02)
        assert c.take_echo(0.010, dt) is None  # not there yet
        assert c.take_echo(0.020, dt) == 20_000
        assert c.take_echo(0.020, dt) is None  # once per grant
        c.grant(10_000, 0.02, 5.0)  # a grant in the past is echoed at once
        assert c.take_echo(0.020, dt) == 20_000

    def test_that_grant_zero_releases_to_real_time_from_the_present(self) -> None:
        c = SimClock(lockstep=True)
        c.grant(1_000_000, 0.0, 0.0)
        c.grant(0, 1.0, 50.0)
        assert not c.lockstep and c.target_s(1.0, 50.2) == pytest.approx(1.2)

    def test_that_a_non_positive_speed_is_refused(self) -> None:
        with pytest.raises(ValueError, match="speed"):
            SimClock(speed=0.0)
        assert math.isinf(SimClock(speed=math.inf).target_s(0.0, 0.0))


class TestLinkFaults:
    def test_that_no_faults_is_a_passthrough(self) -> None:
        f = LinkFaults(FaultsConfig())
        assert f.passthrough
        f.downlink(1.0, b"x")
        assert f.pop_downlink(1.0) == [b"x"]

    def test_that_loss_is_drawn_per_frame_with_the_configured_probability(self) -> None:
        f = LinkFaults(FaultsConfig(uplink_loss=0.3, downlink_loss=0.1), seed=5)
        for i in range(2000):
            f.uplink(0.0, b"%d" % i)
            f.downlink(0.0, b"%d" % i)
        up, down = len(f.pop_uplink(0.0)), len(f.pop_downlink(0.0))
        assert up == pytest.approx(1400, abs=80) and down == pytest.approx(1800, abs=60)
        assert f.stats.uplink_lost == 2000 - up and f.stats.downlink_lost == 2000 - down

    def test_that_latency_delays_in_vehicle_time_and_keeps_order(self) -> None:
        f = LinkFaults(FaultsConfig(downlink_latency_s=0.2))
        f.downlink(1.0, b"a")
        f.downlink(1.1, b"b")
        assert f.pop_downlink(1.19) == []
        assert f.pop_downlink(1.2) == [b"a"]
        assert f.pop_downlink(1.3) == [b"b"]

    def test_that_a_link_drop_silences_both_directions_even_in_flight(self) -> None:
        f = LinkFaults(FaultsConfig(link_drop_start_s=2.0, link_drop_duration_s=1.0, uplink_latency_s=0.5))
        f.uplink(1.8, b"in-flight")  # due at 2.3, inside the outage
        f.uplink(2.5, b"during")
        f.uplink(3.0, b"after")
        assert f.pop_uplink(4.0) == [b"after"]
        assert f.stats.dropped_by_outage == 2 and f.link_down(2.9) and not f.link_down(3.0)

    def test_that_camera_dropouts_follow_their_probability(self) -> None:
        f = LinkFaults(FaultsConfig(camera_dropout=0.25), seed=2)
        lost = sum(f.camera_frame_lost() for _ in range(2000))
        assert lost == pytest.approx(500, abs=60) and f.stats.camera_frames_lost == lost


class TestReturnToLaunch:
    def test_that_rtl_climbs_returns_over_home_and_lands(self) -> None:
        c = Commander()
        c.update(0.0, GROUND)
        assert c.rtl(0.0).result == TEMP_REJECTED  # not flying
        assert c.arm(0.0).accepted
        far = CommanderInput((10.0, 5.0, 2.0), (0, 0, 0), 0.0, 0.0, False)
        c.update(1.0, far)
        assert c.rtl(1.0).accepted and c.mode is Px4Mode.AUTO_RTL
        sp = c.update(1.1, far)
        assert sp.position_m == pytest.approx((10.0, 5.0, 0.07 + 5.0))  # RTL_RETURN_ALT above home
        high = CommanderInput((10.0, 5.0, 5.07), (0, 0, 0), 0.0, 0.0, False)
        c.update(5.0, high)
        sp = c.update(5.1, high)
        assert sp.position_m == pytest.approx((0.0, 0.0, 5.07))  # then over home
        c.update(9.0, CommanderInput((0.1, 0.0, 5.07), (0, 0, 0), 0.0, 0.0, False))
        assert c.mode is Px4Mode.AUTO_LAND


def test_that_a_grant_between_physics_steps_is_echoed_with_the_granted_time() -> None:
    c = SimClock(lockstep=True)
    c.grant(33_333, 0.0, 0.0)  # 30 Hz control ticks are not multiples of the 2 ms step
    assert not c.reached(0.030, 0.002) and c.reached(0.032, 0.002)
    assert c.take_echo(0.032, 0.002) == 33_333


def test_that_unknown_autopilot_params_are_refused_by_name() -> None:
    from hil_sim.px4.autopilot import AutopilotConfig

    with pytest.raises(ValueError, match="COM_OF_LOS_T"):
        AutopilotConfig(params={"COM_OF_LOS_T": 1.0})


def test_that_the_fast_telemetry_conversions_equal_gcs_frames() -> None:
    import numpy as np

    from aerocommon.frames import euler_from_quat, quat_enu_flu_to_ned_frd
    from hil_sim.px4.snapshot import euler_fast, q_enu_flu_to_ned_frd_fast

    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        ref = quat_enu_flu_to_ned_frd(q)
        fast = q_enu_flu_to_ned_frd_fast(tuple(float(c) for c in q))
        assert fast == pytest.approx(tuple(ref), abs=1e-12)
        assert euler_fast(fast) == pytest.approx(euler_from_quat(ref), abs=1e-9)
