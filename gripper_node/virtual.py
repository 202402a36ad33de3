"""The ``virtual`` backend: the UG model (1)-(3) and a load cell driven by the vehicle's own telemetry.

The vehicle's position comes from the autopilot's LOCAL_POSITION_NED (converted to ENU once, here,
at the MAVLink boundary); a virtual payload stands at a position the operator gives in the same
local frame. The open membrane's lowest point hangs ``membrane_offset_m`` below the vehicle's
reference point; its penetration into the payload's top drives eq. (1), beta follows eq. (2), the
state eq. (3), and :class:`~hil_sim.physics.gripper.GraspLogic` decides attachment. Once attached
and lifted the payload hangs: the cell reads its weight (negative). OPEN drops it where the vehicle is.

What it cannot do: the autopilot's airframe (SITL or real) feels none of this force: the vehicle
does not rest on the membrane, and a real payload is not there. Force control closes its loop on
the modelled force while the autopilot flies on its own model; the fit is only as good as the
telemetry's altitude. Sans-IO: the runner feeds telemetry and time.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from aerocommon.constants import STANDARD_GRAVITY_M_S2
from gripper_node.hardware import Action, Fault, Reading
from hil_sim.physics.gripper import GraspLogic, UgGripper, UgParams

__all__ = ["VirtualGripper", "VirtualPayload"]

_Z_SMOOTHING = 0.2


@dataclass(frozen=True, slots=True)
class VirtualPayload:
    """A payload in the autopilot's local frame, ENU: bottom centre [m], size, mass."""

    x_m: float
    y_m: float
    z_m: float = 0.0
    diameter_m: float = 0.06
    height_m: float = 0.08
    mass_kg: float = 0.2


class VirtualGripper:
    """UG model + virtual load cell on the vehicle's telemetry; implements Hardware."""

    def __init__(self, payload: VirtualPayload, *, membrane_offset_m: float = 0.109,
                 membrane_radius_m: float = 0.0375, noise_n: float = 0.02, seed: int = 0,
                 xy_tolerance_m: float = 0.10, params: UgParams | None = None) -> None:
        p = params if params is not None else UgParams(payload_diameter_m=payload.diameter_m)
        self.ug = UgGripper(p)
        self.logic = GraspLogic(p)
        self.payload = payload
        self._offset_m = membrane_offset_m
        # over the payload: within the two radii plus the estimate's horizontal error (EKF2: cm)
        self._reach_m = membrane_radius_m + payload.diameter_m / 2.0 + xy_tolerance_m
        self._noise_n = noise_n
        self._rng = random.Random(seed)
        self._vehicle_enu: tuple[float, float, float] | None = None
        self._t_s: float | None = None
        self._force_n = 0.0
        self._bias_n = 0.0
        self._tares = 0
        self._carried = False

    def observe_local_position_ned(self, x_n: float, y_e: float, z_d: float) -> None:
        """The autopilot's LOCAL_POSITION_NED x, y, z (north, east, down) [m].

        The altitude is low-passed (a = 0.2 per sample, ~0.1 s at PX4's 30-50 Hz): a real cell does
        not see the estimator's centimetre jumps, and at ~4 N/mm on the jammed filler a raw jump would."""
        if self._vehicle_enu is None:
            self._vehicle_enu = (y_e, x_n, -z_d)
            return
        z = self._vehicle_enu[2] + _Z_SMOOTHING * (-z_d - self._vehicle_enu[2])
        self._vehicle_enu = (y_e, x_n, z)

    # -- Hardware ------------------------------------------------------------------------
    def request(self, action: Action, t_s: float) -> str | None:
        self.step(t_s)
        if action is Action.TARE:
            self._bias_n += self._force_n
            self._tares += 1
        else:
            self.ug.command(action is Action.CLOSE)
        return None

    def reading(self, t_s: float) -> Reading:
        self.step(t_s)
        if self._vehicle_enu is None:                      # no telemetry yet: the cell knows nothing
            return Reading(math.nan, self.ug.beta, self.ug.close_commanded, self._tares,
                           Fault.SIMULATED | Fault.LOAD_CELL, self.logic.attached)
        noise = self._rng.gauss(0.0, self._noise_n) if self._noise_n > 0 else 0.0
        return Reading(self._force_n - self._bias_n + noise, self.ug.beta, self.ug.close_commanded,
                       self._tares, Fault.SIMULATED, self.logic.attached)

    # -- model ---------------------------------------------------------------------------
    def penetration_m(self) -> float | None:
        """Open membrane's lowest point below the payload's top [m]; None when not above it."""
        if self._vehicle_enu is None:
            return None
        vx, vy, vz = self._vehicle_enu
        if math.hypot(vx - self.payload.x_m, vy - self.payload.y_m) > self._reach_m:
            return None
        return self.payload.z_m + self.payload.height_m - (vz - self._offset_m)

    def step(self, t_s: float) -> None:
        """Advance beta to ``t_s`` and recompute the contact force and attachment."""
        if self._t_s is not None and t_s > self._t_s:
            self.ug.step(t_s - self._t_s)
        self._t_s = t_s if self._t_s is None else max(self._t_s, t_s)
        x = self.penetration_m() if not self._carried else None
        contact = x is not None and self.ug.in_contact(x)
        force = self.ug.force_n(x) if contact and x is not None else 0.0
        if self._carried:
            force = -self.payload.mass_kg * STANDARD_GRAVITY_M_S2
        attached = self.logic.update(t_s, contact, force, self.ug.state, self.ug.close_commanded)
        if attached and not contact and not self._carried:
            self._carried = True                           # lifted off: the payload hangs from the membrane
            force = -self.payload.mass_kg * STANDARD_GRAVITY_M_S2
        elif self._carried and not attached:
            self._drop()
            force = 0.0
        self._force_n = force

    def _drop(self) -> None:
        """The payload falls where the vehicle is (to the level it was picked from)."""
        self._carried = False
        if self._vehicle_enu is not None:
            vx, vy, _ = self._vehicle_enu
            p = self.payload
            self.payload = VirtualPayload(vx, vy, p.z_m, p.diameter_m, p.height_m, p.mass_kg)
