"""What the gripper node asks of a backend (microcontroller or model), sans-IO.

A backend is driven by the node's clock: ``request`` starts an action (or says why it cannot),
``reading`` reports what the hardware measures now. Unknown quantities are NaN, never a plausible
number; faults are :class:`Fault` bits, the same values as the dialect's UG_GRIPPER_FLAGS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import Protocol

from mavlink_dialect import jamming_gripper as mav

__all__ = ["Action", "Fault", "Hardware", "Reading"]


class Action(IntEnum):
    """What a command asks; values equal the dialect's UG_GRIPPER_ACTION."""

    CLOSE = mav.UG_GRIPPER_ACTION_CLOSE
    OPEN = mav.UG_GRIPPER_ACTION_OPEN
    TARE = mav.UG_GRIPPER_ACTION_TARE


class Fault(IntFlag):
    """Health bits; values equal the dialect's UG_GRIPPER_FLAGS."""

    NONE = 0
    LOAD_CELL = mav.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT
    CONTROLLER_LOST = mav.UG_GRIPPER_FLAGS_CONTROLLER_LOST
    ACTUATOR = mav.UG_GRIPPER_FLAGS_ACTUATOR_FAULT
    BUSY = mav.UG_GRIPPER_FLAGS_BUSY
    SIMULATED = mav.UG_GRIPPER_FLAGS_SIMULATED


@dataclass(frozen=True, slots=True)
class Reading:
    """One sample of the gripper's hardware.

    force_n: load cell, compression positive, tare applied; NaN when the cell is dead.
    beta: free volume 1 open .. 0 jammed (measured or modelled by the MCU); NaN when unknown.
    close_commanded: the actuators are set to jam (pump on, valve shut); None when unknown.
    tares: how many tares the hardware has completed (a TARE is done when this grows).
    faults: what is wrong now.
    attached: the backend knows a payload is held (the model does; hardware: None, the node infers it).
    """

    force_n: float
    beta: float
    close_commanded: bool | None
    tares: int
    faults: Fault
    attached: bool | None = None

    @property
    def force_valid(self) -> bool:
        return math.isfinite(self.force_n) and not self.faults & (Fault.LOAD_CELL | Fault.CONTROLLER_LOST)


class Hardware(Protocol):
    """A gripper backend on the node's clock (seconds, monotonic)."""

    def request(self, action: Action, t_s: float) -> str | None:
        """Start ``action``; None when started, else the reason it cannot be done."""
        ...

    def reading(self, t_s: float) -> Reading:
        """What the hardware measures at ``t_s``."""
        ...
