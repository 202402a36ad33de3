"""sim.realism (issue 12) on the wire: a raw-socket client on 127.0.0.1 (lockstep, real Simulation) sees
PX4's frames, default rates and link data rate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_sim_mavlink import lockstep_sim, run

from hil_sim.config.realism import RealismConfig
from hil_sim.config.sim import SimConfig, VehicleParams
from mavlink_dialect import jamming_gripper as mav

_R = 6_378_137.0
START = (5.0, -3.0, 0.0)  # world ENU: the vehicle does not boot at the world origin


def _cfg(preset: str, **realism: object) -> SimConfig:
    return SimConfig(vehicle=VehicleParams(start_position_m=START, start_yaw_rad=0.3),
                     realism=RealismConfig.model_validate({"preset": preset, **realism}))


def _counts(msgs: list) -> dict[str, int]:
    """Messages of the autopilot (component 1) by type; the gripper component's are apart."""
    out: dict[str, int] = {}
    for m in msgs:
        if m.get_srcComponent() != 1:
            continue
        out[m.get_type()] = out.get(m.get_type(), 0) + 1
    return out


class TestFrames:
    async def test_that_a_client_at_rest_sees_local_position_near_zero_wherever_the_vehicle_boots(self) -> None:
        async with lockstep_sim(_cfg("px4")) as (srv, p):
            msgs = await run(p.step, 2.0)
            truth = srv.truth()
        lp = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED"][-20:]
        assert all(math.hypot(m.x, m.y) < 0.2 and abs(m.z) < 0.2 for m in lp)
        origin = p.last("GPS_GLOBAL_ORIGIN", msgs)
        assert origin is not None
        lat0 = 49.6266 + math.degrees(START[1] / _R)
        lon0 = 6.1590 + math.degrees(START[0] / (_R * math.cos(math.radians(49.6266))))
        assert origin.latitude == pytest.approx(lat0 * 1e7, abs=30) and origin.longitude == pytest.approx(lon0 * 1e7, abs=30)
        gpi = p.last("GLOBAL_POSITION_INT", msgs)
        assert gpi.lat == pytest.approx(lat0 * 1e7, abs=50)  # the global position is where it really is
        home = p.last("HOME_POSITION", msgs)
        assert home is not None and math.hypot(home.x, home.y) < 0.01
        att = p.last("ATTITUDE", msgs)
        assert att.yaw == pytest.approx(math.pi / 2 - 0.3, abs=0.05)  # yaw from north, as PX4
        assert truth["source"] == "simulator truth" and truth["position_m"][0] == pytest.approx(START[0], abs=0.01)
        st = p.last("SYS_STATUS", msgs)  # the safety pilot's RC receiver, as PX4 reports it
        assert st.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
        assert truth["local_origin_m"][:2] == pytest.approx(START[:2], abs=0.01)  # body origin above the feet

    async def test_that_position_noise_on_the_wire_has_the_configured_statistics(self) -> None:
        cfg = _cfg("px4", estimator={"pos_noise_std_m": 0.02, "pos_bias_std_m": 0.03, "delay_s": 0.03})
        async with lockstep_sim(cfg) as (_srv, p):
            msgs = await run(p.step, 6.0)
        xs = np.array([(m.x, m.y, m.z) for m in msgs if m.get_type() == "LOCAL_POSITION_NED"][30:])
        assert len(xs) > 120
        # Over 5 s the sensor's slow error (tau 60 s) barely moves; its white noise reaches the wire through
        # the fusion (a filter, not a noise source on the output): a spread above 0 and below the sensor's.
        assert np.all(np.std(xs, axis=0) > 0.0005) and np.all(np.std(xs, axis=0) < 0.02)
        assert np.all(np.abs(np.mean(xs, axis=0)) < 4 * 0.03)

    async def test_that_ideal_keeps_the_world_frame_on_the_wire(self) -> None:
        async with lockstep_sim(_cfg("ideal")) as (_srv, p):
            msgs = await run(p.step, 1.0)
        lp = p.last("LOCAL_POSITION_NED", msgs)
        assert (lp.x, lp.y) == pytest.approx((START[1], START[0]), abs=0.01)
        assert not p.last("SYS_STATUS", msgs).onboard_control_sensors_present & mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER

    async def test_that_local_setpoints_are_relative_to_the_boot_position(self) -> None:
        async with lockstep_sim(_cfg("px4")) as (srv, p):
            def hold_here(q) -> None:  # position (0, 0, -1.5) NED: 1.5 m above the boot point
                q.send(q.mav.set_position_target_local_ned_encode(
                    0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1000, 0, 0, -1.5, 0, 0, 0, 0, 0, 0, 0, 0))
            await run(p.step, 0.3, hold_here)
            assert (await run(p.command, mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)).result == mav.MAV_RESULT_ACCEPTED
            assert (await run(p.command, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == mav.MAV_RESULT_ACCEPTED
            await run(p.step, 6.0, hold_here)
            x, y, z = srv.truth()["position_m"]
        assert (x, y) == pytest.approx(START[:2], abs=0.25) and z == pytest.approx(1.5, abs=0.25)


class TestRates:
    async def test_that_default_rates_are_px4_onboard_within_20_percent_on_px4(self) -> None:
        async with lockstep_sim(_cfg("px4")) as (_srv, p):
            msgs = await run(p.step, 4.0)
        c = _counts(msgs)
        for kind, hz in [("ATTITUDE", 100), ("ATTITUDE_QUATERNION", 50), ("LOCAL_POSITION_NED", 30),
                         ("GLOBAL_POSITION_INT", 50), ("ALTITUDE", 10), ("EXTENDED_SYS_STATE", 5),
                         ("SYS_STATUS", 5), ("HEARTBEAT", 1), ("GPS_GLOBAL_ORIGIN", 1)]:
            assert c.get(kind, 0) == pytest.approx(4 * hz, rel=0.2, abs=1), kind

    async def test_that_a_57600_baud_link_stays_under_capacity_and_scales_streams(self) -> None:
        cfg = _cfg("px4", link={"kind": "radio"})
        capacity = cfg.realism.link.capacity_b_s
        assert capacity is not None
        async with lockstep_sim(cfg) as (srv, p):
            # The command crosses the 57600-baud wire in vehicle time: step while it does.
            p.send(p.mav.command_long_encode(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                             mav.MAVLINK_MSG_ID_ATTITUDE, 5_000, 0, 0, 0, 0, 0))
            first = await run(p.step, 1.5)  # rate_mult settles
            ack = p.last("COMMAND_ACK", first)
            assert ack.result == mav.MAV_RESULT_ACCEPTED  # 200 Hz asked: PX4 accepts, then rate-limits
            msgs = await run(p.step, 5.0)
            mult = srv.links[0].limiter.rate_mult  # type: ignore[union-attr]
        sent = sum(len(m.get_msgbuf()) for m in msgs)
        assert sent / 5.0 < capacity and sent / 5.0 > 0.3 * capacity  # uses the link, never overfills it
        c = _counts(msgs)
        assert mult < 0.5
        assert c["ATTITUDE"] / 5.0 == pytest.approx(200 * mult, rel=0.25)
        assert c["HEARTBEAT"] >= 5  # constant-rate stream, never scaled

    async def test_that_set_message_interval_changes_rates_within_an_unlimited_link(self) -> None:
        async with lockstep_sim(_cfg("px4")) as (_srv, p):
            ack = await run(p.command, mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20_000)
            assert ack.result == mav.MAV_RESULT_ACCEPTED
            msgs = await run(p.step, 2.0)
        assert _counts(msgs)["LOCAL_POSITION_NED"] == pytest.approx(100, rel=0.1)
