"""What the autopilot knows of the vehicle at one tick: a :class:`VehicleSnapshot` (ENU/FLU, vehicle time).

The commander, the flight stack and the telemetry streams all work on the estimate
(:mod:`hil_sim.px4.realism`, truth on ``ideal``); :func:`snapshot_of` reads the truth from the simulation. The NED/FRD
views are pure-Python versions of ``aerocommon.frames``' conversions for the 100 Hz telemetry path
(numpy's overhead on 4-vectors cost ~0.1 ms per call); tests/test_sim_mavlink_units.py checks them
against aerocommon.frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from aerocommon.types import Vec3
from hil_sim.physics.simulation import Controller, Quat, Simulation

__all__ = ["AutopilotState", "VehicleSnapshot", "euler_fast", "q_enu_flu_to_ned_frd_fast", "snapshot_of"]


@dataclass(frozen=True)
class VehicleSnapshot:
    """The vehicle state every builder of one tick reads (ENU / FLU, vehicle time).

    The NED/FRD views are computed once per snapshot, on first use (several streams share them).
    """

    t_s: float
    position_m: Vec3
    velocity_m_s: Vec3
    q_wxyz: Quat
    rates_flu_rad_s: Vec3
    yaw_enu_rad: float
    tilt_rad: float
    landed: bool

    @cached_property
    def q_ned_frd(self) -> Quat:
        return q_enu_flu_to_ned_frd_fast(self.q_wxyz)

    @cached_property
    def euler_ned_rad(self) -> Vec3:
        return euler_fast(self.q_ned_frd)

    @cached_property
    def rates_frd_rad_s(self) -> Vec3:
        p, q, r = self.rates_flu_rad_s
        return (p, -q, -r)

    @cached_property
    def position_ned_m(self) -> Vec3:
        e, n, u = self.position_m
        return (n, e, -u)

    @cached_property
    def velocity_ned_m_s(self) -> Vec3:
        e, n, u = self.velocity_m_s
        return (n, e, -u)


_S = math.sqrt(0.5)


def q_enu_flu_to_ned_frd_fast(q: Quat) -> Quat:
    """Same as aerocommon.frames.quat_enu_flu_to_ned_frd: q_NED_ENU * q * q_FLU_FRD, w >= 0."""
    w, x, y, z = q
    # q_NED_ENU = (0, s, s, 0); a * q:
    aw, ax, ay, az = _S * (-x - y), _S * (w + z), _S * (w - z), _S * (y - x)
    # (a) * q_FLU_FRD with q_FLU_FRD = (0, 1, 0, 0):
    rw, rx, ry, rz = -ax, aw, az, -ay
    n = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    if rw < 0.0:
        n = -n
    return (rw / n, rx / n, ry / n, rz / n)


def euler_fast(q: Quat) -> Vec3:
    """Same as aerocommon.frames.euler_from_quat (intrinsic Z-Y-X roll, pitch, yaw) for a unit quaternion."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def snapshot_of(sim: Simulation[Controller]) -> VehicleSnapshot:
    """Read the simulation's truth into a snapshot (the land detector is the controller's)."""
    tr = sim.truth()
    w, x, y, z = tr.q_wxyz
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
    return VehicleSnapshot(float(sim.t_s), tr.position_m, tr.velocity_m_s, tr.q_wxyz, tr.rates_flu_rad_s,
                           yaw, tilt, bool(tr.landed))


@dataclass(slots=True)
class AutopilotState:
    """What the autopilot believes at its last tick; the autopilot writes it, its helpers read it.

    ``estimate`` is what PX4 knows (= ``truth`` on the ``ideal`` preset): the commander flies on it and
    telemetry reports it; ``truth`` is for logs and tests; ``armed_time_s`` drains the simulated battery.
    """

    estimate: VehicleSnapshot
    truth: VehicleSnapshot
    armed_time_s: float = 0.0
