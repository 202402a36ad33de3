"""Hexacopter propulsion model: rotor geometry, mixer, first-order motor lag, rotor wrench and drag.

Pure model (no pybullet): the simulation asks it for the body wrench each physics step and applies it.
Body frame FLU. Rotor ``i`` sits at azimuth ``30 deg + 60 deg * i`` from +x on a circle of
``arm_length_m`` (an "x" hexacopter, as the authors' firefly_ug); rotors 0, 2, 4 spin CCW seen from
above and 1, 3, 5 CW. A CCW rotor's drag torque on the body is ``-k_moment * thrust`` about +z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from hil_sim.config.sim import VehicleParams

__all__ = ["Airframe", "Mixer", "allocation_matrix", "rotor_layout"]


def rotor_layout(params: VehicleParams) -> tuple[list[tuple[float, float]], list[int]]:
    """Rotor positions (x, y) in body FLU [m] and spin signs (+1 CCW from above, -1 CW)."""
    positions = []
    spins = []
    for i in range(params.rotor_count):
        az = math.radians(30.0 + 60.0 * i)
        positions.append((params.arm_length_m * math.cos(az), params.arm_length_m * math.sin(az)))
        spins.append(1 if i % 2 == 0 else -1)
    return positions, spins


def allocation_matrix(params: VehicleParams) -> NDArray[np.float64]:
    """4 x n matrix mapping rotor thrusts [N] to (collective thrust, tau_x, tau_y, tau_z) in FLU."""
    positions, spins = rotor_layout(params)
    a = np.zeros((4, params.rotor_count))
    for i, ((x, y), s) in enumerate(zip(positions, spins, strict=True)):
        a[:, i] = (1.0, y, -x, -s * params.k_moment_m)
    return a


class Mixer:
    """Collective thrust + body torques -> per-rotor thrusts, with PX4-like saturation priorities.

    Roll/pitch torque has priority over yaw (yaw authority is cut first), then the collective is
    shifted to keep the attitude torque, then everything is clipped to [idle, max].
    """

    def __init__(self, params: VehicleParams) -> None:
        self._n = params.rotor_count
        self.max_rotor_thrust_n = params.k_thrust_n_s2 * params.max_rotor_speed_rad_s**2
        self.idle_rotor_thrust_n = params.idle_thrust_fraction * self.max_rotor_thrust_n
        b = np.linalg.pinv(allocation_matrix(params))  # n x 4
        self._b_rp = [(float(b[i, 1]), float(b[i, 2])) for i in range(self._n)]
        self._b_yaw = [float(b[i, 3]) for i in range(self._n)]

    def mix(self, thrust_n: float, torque_flu_n_m: Sequence[float]) -> list[float]:
        """Per-rotor thrust commands [N] for a collective thrust [N] and body torque (FLU) [N m]."""
        tx, ty, tz = torque_flu_n_m
        lo, hi = self.idle_rotor_thrust_n, self.max_rotor_thrust_n
        base = thrust_n / self._n
        rp = [bx * tx + by * ty for bx, by in self._b_rp]
        yaw = [b * tz for b in self._b_yaw]
        out = [base + r + y for r, y in zip(rp, yaw, strict=True)]
        if max(out) > hi or min(out) < lo:
            # Cut yaw until the roll/pitch + collective fits (or yaw is gone).
            k = 1.0
            for r, y in zip(rp, yaw, strict=True):
                v = base + r + y
                if v > hi and y > 0.0:
                    k = min(k, max(0.0, (hi - base - r) / y))
                elif v < lo and y < 0.0:
                    k = min(k, max(0.0, (lo - base - r) / y))
            out = [base + r + k * y for r, y in zip(rp, yaw, strict=True)]
            top, bottom = max(out), min(out)
            if top > hi and bottom - (top - hi) >= lo:
                out = [v - (top - hi) for v in out]
            elif bottom < lo and top + (lo - bottom) <= hi:
                out = [v + (lo - bottom) for v in out]
            out = [min(hi, max(lo, v)) for v in out]
        return out


class Airframe:
    """Motor dynamics and the rotor wrench on the body.

    Motor lag is first order on rotor speed (``tau_up`` speeding up, ``tau_down`` slowing down); thrust
    and drag torque follow the speed quadratically. A stopped airframe (disarmed) spins down with the
    same lag.
    """

    def __init__(self, params: VehicleParams, dt_s: float) -> None:
        self.params = params
        self._k = params.k_thrust_n_s2
        self._km = params.k_moment_m
        self._w_max = params.max_rotor_speed_rad_s
        self._a_up = 1.0 - math.exp(-dt_s / params.motor_tau_up_s)
        self._a_down = 1.0 - math.exp(-dt_s / params.motor_tau_down_s)
        positions, spins = rotor_layout(params)
        self._rows = [(y, -x, -s * self._km) for (x, y), s in zip(positions, spins, strict=True)]
        self._w = [0.0] * params.rotor_count
        self._w_cmd = [0.0] * params.rotor_count
        self.drag = params.linear_drag_n_s_m

    @property
    def rotor_speeds_rad_s(self) -> tuple[float, ...]:
        """Current rotor speeds [rad/s]."""
        return tuple(self._w)

    def command(self, rotor_thrust_n: Sequence[float]) -> None:
        """Set the per-rotor thrust targets [N]; speeds are clamped to the rotor limit."""
        k, w_max = self._k, self._w_max
        self._w_cmd = [min(w_max, math.sqrt(t / k)) if t > 0.0 else 0.0 for t in rotor_thrust_n]

    def stop(self) -> None:
        """Command all rotors to zero speed (disarmed)."""
        self._w_cmd = [0.0] * len(self._w)

    def step(self) -> tuple[float, float, float, float]:
        """Advance the motors one physics step; return (thrust_n, tau_x, tau_y, tau_z) in body FLU."""
        a_up, a_down, k = self._a_up, self._a_down, self._k
        w = self._w
        thrust = tx = ty = tz = 0.0
        for i, wc in enumerate(self._w_cmd):
            wi = w[i]
            wi += (a_up if wc > wi else a_down) * (wc - wi)
            w[i] = wi
            t = k * wi * wi
            r = self._rows[i]
            thrust += t
            tx += r[0] * t
            ty += r[1] * t
            tz += r[2] * t
        return thrust, tx, ty, tz
