"""Simulator truth for judging a run: labelled, world ENU, never on the wire (issue 12 item 7).

`SimServer.truth()` returns it as a JSON row (tests and tools judge a run with it; the composition
root's summary reads the simulation itself). It includes what the autopilot reports instead (its
estimate and the gripper's own beta), so a judge can see the difference.
"""

from __future__ import annotations

from typing import Any

from hil_sim.px4.autopilot import Autopilot
from hil_sim.px4.vehicle import Px4Simulation

__all__ = ["truth_snapshot"]


def truth_snapshot(sim: Px4Simulation | None, ap: Autopilot | None) -> dict[str, Any]:
    """The simulation's true state next to what the autopilot reports; ``running: False`` before start."""
    if sim is None or ap is None:
        return {"source": "simulator truth", "running": False}
    tr = sim.truth()
    est = ap.snapshot
    (px, py, pz), _ = sim.payload_pose()
    err = tuple(e - t for e, t in zip(est.position_m, ap.truth_snapshot.position_m, strict=True))
    rz = ap.realism
    return {
        "source": "simulator truth",
        "t_s": float(sim.t_s),
        "position_m": tuple(tr.position_m),
        "velocity_m_s": tuple(tr.velocity_m_s),
        "q_wxyz": tuple(tr.q_wxyz),
        "payload_attached": bool(sim.payload_attached),
        "payload_position_m": (px, py, pz),
        "beta": float(sim.gripper.beta),
        "beta_reported": rz.beta_estimate.beta if rz.beta_estimate is not None else float(sim.gripper.beta),
        "hover_thrust_reported": float(sim.flight.hover_thrust),
        "estimate_error_m": err,
        "local_origin_m": rz.local_origin_m,
        "collisions": int(sim.collisions),
        "min_clearance_m": float(sim.min_clearance_m),
    }
