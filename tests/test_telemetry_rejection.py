"""Implausible telemetry and parameter values are dropped and counted, never folded into the state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_vehicle_commands import vehicle_and_autopilot

from gcs.link.errors import LinkTimeout
from gcs.vehicle.plausibility import param_reject_reason, reject_reason
from gcs.vehicle.state import VehicleStateTracker
from mavlink_dialect.codec import MavCodec, dialect

PX4 = MavCodec(1, 1)
NAN, INF = math.nan, math.inf


def _decoded(msg):
    [decoded] = MavCodec(255, 190).feed(PX4.encode(msg))
    return decoded


def _pos(x=1.0, y=2.0, z=-3.0, vx=0.0, vy=0.0, vz=0.0, t=1000):
    return PX4.mav.local_position_ned_encode(t, x, y, z, vx, vy, vz)


def _att(roll=0.1, pitch=0.0, yaw=0.0, p=0.0, t=1000):
    return PX4.mav.attitude_encode(t, roll, pitch, yaw, p, 0.0, 0.0)


def _quat(q=(1.0, 0.0, 0.0, 0.0), p=0.0, t=1000):
    return PX4.mav.attitude_quaternion_encode(t, *q, p, 0.0, 0.0)


def _grip(force=-1.0, beta=0.2, mass=0.1, t=1_000_000):
    return PX4.mav.ug_gripper_status_encode(t, force, beta, mass, 2, 1, 1)


BAD = {
    "position NaN": (_pos(x=NAN), "LOCAL_POSITION_NED", "x is not finite"),
    "position inf": (_pos(z=-INF), "LOCAL_POSITION_NED", "z is not finite"),
    "position 1e7 m": (_pos(y=1e7), "LOCAL_POSITION_NED", "beyond"),
    "velocity NaN": (_pos(vz=NAN), "LOCAL_POSITION_NED", "vz is not finite"),
    "velocity 1 km/s": (_pos(vx=1000.0), "LOCAL_POSITION_NED", "vx"),
    "attitude NaN": (_att(roll=NAN), "ATTITUDE", "roll is not finite"),
    "attitude 10 rad": (_att(pitch=10.0), "ATTITUDE", "pitch"),
    "attitude rate inf": (_att(p=INF), "ATTITUDE", "rollspeed is not finite"),
    "quaternion NaN": (_quat(q=(NAN, 0.0, 0.0, 0.0)), "ATTITUDE_QUATERNION", "q1 is not finite"),
    "quaternion zero": (_quat(q=(0.0, 0.0, 0.0, 0.0)), "ATTITUDE_QUATERNION", "norm"),
    "quaternion rate 1e3": (_quat(p=1e3), "ATTITUDE_QUATERNION", "rollspeed"),
    "gripper force NaN": (_grip(force=NAN), "UG_GRIPPER_STATUS", "force is not finite"),
    "gripper force 1e6": (_grip(force=1e6), "UG_GRIPPER_STATUS", "force"),
    "gripper beta inf": (_grip(beta=INF), "UG_GRIPPER_STATUS", "beta is not finite"),
    "gripper beta -1": (_grip(beta=-1.0), "UG_GRIPPER_STATUS", "below 0"),
    "gripper mass inf": (_grip(mass=INF), "UG_GRIPPER_STATUS", "payload_mass"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_that_an_implausible_message_is_dropped_counted_and_named(name: str) -> None:
    msg, kind, reason = BAD[name]
    t = VehicleStateTracker()
    # a good reading first: the bad one must not overwrite it
    good = {"LOCAL_POSITION_NED": _pos(t=500), "ATTITUDE": _att(t=500), "ATTITUDE_QUATERNION": _quat(t=500),
            "UG_GRIPPER_STATUS": _grip(t=500_000)}[kind]
    assert t.handle(_decoded(good))
    before = t.state
    assert not t.handle(_decoded(msg))
    assert t.state is before  # nothing of it reached the state (or vehicle time)
    assert t.rejected == {kind: 1}
    assert t.last_rejection is not None and t.last_rejection.startswith(kind) and reason in t.last_rejection


def test_that_plausible_values_pass_and_nan_mass_means_unknown() -> None:
    t = VehicleStateTracker()
    for msg in (_pos(), _att(roll=-math.pi), _quat(q=(0.0, 0.0, 0.0, 1.0)), _grip(mass=NAN)):
        assert reject_reason(_decoded(msg)) is None
        assert t.handle(_decoded(msg))
    assert t.rejected == {}
    assert np.allclose(t.state.position_enu_m, [2.0, 1.0, 3.0])


def test_that_the_state_keeps_flowing_after_rejections() -> None:
    t = VehicleStateTracker()
    for k in range(5):
        t.handle(_decoded(_pos(x=NAN, t=100 * k)))
    assert t.handle(_decoded(_pos(x=4.0, t=900)))
    assert t.rejected == {"LOCAL_POSITION_NED": 5}
    assert t.state.position_enu_m[1] == pytest.approx(4.0) and t.state.position_t_s == pytest.approx(0.9)


def test_param_reject_reason() -> None:
    assert param_reject_reason(NAN) and param_reject_reason(-INF)
    assert param_reject_reason(2.5) is None and param_reject_reason(7) is None


async def test_that_a_non_finite_parameter_is_never_returned() -> None:
    async with vehicle_and_autopilot() as (vehicle, ap):
        ap.params = {"COM_OF_LOSS_T": (NAN, dialect.MAV_PARAM_TYPE_REAL32),
                     "MIS_TAKEOFF_ALT": (2.5, dialect.MAV_PARAM_TYPE_REAL32)}
        with pytest.raises(LinkTimeout, match="COM_OF_LOSS_T.*not finite"):
            await vehicle.get_param("COM_OF_LOSS_T")
        assert vehicle.tracker.rejected["PARAM_VALUE"] == vehicle.command_retries + 1
        assert (await vehicle.get_param("MIS_TAKEOFF_ALT")).value == pytest.approx(2.5)
