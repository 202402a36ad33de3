"""The simulated PX4 vehicle: the physics (:class:`~hil_sim.physics.simulation.Simulation`) stepping PX4's
flight stack (:class:`~hil_sim.px4.flight_stack.FlightStack`), built from one ``sim:`` configuration.

The physics knows no autopilot; it steps whatever :class:`~hil_sim.physics.simulation.Controller` it is
given. This is where the PX4 side injects its cascade, so the server, the tests and the benchmarks
build the same vehicle.
"""

from __future__ import annotations

from hil_sim.config.sim import SimConfig
from hil_sim.physics.simulation import Simulation
from hil_sim.px4.flight_stack import FlightStack

__all__ = ["Px4Simulation", "px4_flight_stack", "px4_simulation"]

Px4Simulation = Simulation[FlightStack]


def px4_flight_stack(config: SimConfig) -> FlightStack:
    """PX4's cascade for the configured vehicle, gains and gravity."""
    return FlightStack(config.vehicle, config.flight_stack, config.physics.gravity_m_s2)


def px4_simulation(config: SimConfig | None = None, seed: int = 0, *, egl: bool | None = None) -> Px4Simulation:
    """A :class:`Simulation` of ``config`` (default: an empty world) flown by PX4's flight stack.

    ``seed`` and ``egl`` as :class:`Simulation`'s (noise seed; load the EGL renderer plugin).
    """
    cfg = config if config is not None else SimConfig()
    return Simulation(cfg, seed, controller=px4_flight_stack(cfg), egl=egl)
