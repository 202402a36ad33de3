"""Guidance geometry: where the MPC (8) is sent and where it looks, per flight leg.

Theory of operation
-------------------
A leg (approach, transit, return) is a list of via points at cruise altitude followed by the leg's
end; `LegProgress.leg` advances when the vehicle passes within `route.via_radius_m` of the next via.
On the approach's last leg the end is the payload: p_vis is the camera estimate once confirmed
(else the mission's prior); before it is seen the vehicle looks from a stand-off point where the
camera's optical axis meets the estimate (directly above it the payload is out of view); once
confirmed the goal is above the payload, where the funnel (24)-(27) shapes the descent.
`Guidance.velocity` re-solves the MPC at `vehicle.mpc_rate_hz` and holds u in between; u is in the
yaw frame and goes out as a world ENU velocity. `hold_velocity` is the simple P-law used near the
ground (take-off, lift, drop-off, landing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs.flightlog.summary import RunStats
from gcs.mission import events as ev
from gcs.mission.observation import Observation
from gcs.mission.schema import Mission
from gcs.mpc import Ellipse, TrajectoryMpc
from gcs.perception import PerceptionPipeline

__all__ = ["Guidance", "LegProgress", "hold_velocity"]

Vec3 = tuple[float, float, float]


@dataclass(slots=True)
class LegProgress:
    """Progress along one leg; reset when a new leg starts."""

    leg: int = 0  # index of the next via point (== len(via) on the final leg)
    near_since: float | None = None  # at the stand-off point, payload still unseen, since
    lost_since: float | None = None  # confirmed payload without a current detection, since
    standoff: tuple[float, float] | None = None  # where the camera looks from before the payload is seen


def _clip(v: float, lim: float) -> float:
    return max(-lim, min(lim, v))


def hold_velocity(obs: Observation, xy: tuple[float, float], z: float, vmax: float = 0.5,
                  vz: float | None = None) -> ev.VelocitySetpoint:
    """P-law to a point: 0.8 /s in xy (|v| <= vmax), 1 /s in z (<= 0.5 m/s) unless `vz` is given."""
    vx = _clip(0.8 * (xy[0] - obs.position_m[0]), vmax)
    vy = _clip(0.8 * (xy[1] - obs.position_m[1]), vmax)
    vz_cmd = _clip(1.0 * (z - obs.position_m[2]), 0.5) if vz is None else vz
    return ev.VelocitySetpoint((vx, vy, vz_cmd), 0.0)


class Guidance:
    """Leg progress, yaw references and the MPC's hold between solves for one mission."""

    def __init__(self, mission: Mission, mpc: TrajectoryMpc, obstacles: list[Ellipse], prior_centre_m: Vec3) -> None:
        self.m = mission
        self.mpc = mpc
        self.obstacles = obstacles
        self.prior_centre_m = prior_centre_m
        self.legs = LegProgress()
        self.yaw_ref: float | None = None  # camera-pointing yaw on the approach (kept when near the payload)
        self.yaw_hold = mission.home.yaw_rad  # fixed yaw of transit, return and force mode
        self.mpc_row: dict[str, Any] = {}  # the latest solve, for the signal table
        self._next_solve_t = -math.inf
        self._u = np.zeros(4)

    def start_leg(self, leg: int = 0) -> None:
        self.legs = LegProgress(leg=leg)

    @property
    def cruise_z_m(self) -> float:
        return self.m.home.position_m[2] + self.m.flight.cruise_altitude_m

    def target(self, perception: PerceptionPipeline) -> tuple[Vec3, bool]:
        """Payload centre (camera estimate once confirmed, else the prior) and whether confirmed."""
        est = perception.estimate_enu_m
        if perception.confirmed and est is not None:
            return (float(est[0]), float(est[1]), float(est[2])), True
        return self.prior_centre_m, False

    def _next_via(self, obs: Observation, via: tuple[tuple[float, float], ...]) -> Vec3 | None:
        while self.legs.leg < len(via) and math.dist(obs.position_m[:2], via[self.legs.leg]) < self.m.route.via_radius_m:
            self.legs.leg += 1
        if self.legs.leg < len(via):
            return (via[self.legs.leg][0], via[self.legs.leg][1], self.cruise_z_m)
        return None

    def leg_goal(self, obs: Observation, via: tuple[tuple[float, float], ...], end: Vec3) -> tuple[Vec3, bool]:
        """(MPC goal, on the final leg) for a leg through `via` to `end`."""
        goal = self._next_via(obs, via)
        return (goal, False) if goal is not None else (end, True)

    def approach_goal(self, obs: Observation, perception: PerceptionPipeline) -> tuple[Vec3, bool]:
        """(MPC goal, on the final leg) of the approach: via points, then the stand-off or the funnel top."""
        goal = self._next_via(obs, self.m.route.approach_via_m)
        if goal is not None:
            return goal, False
        (tx, ty, _), confirmed = self.target(perception)
        top = self.m.payload.position_m[2]
        if confirmed:
            self.legs.standoff = None
            return (tx, ty, top + self.m.vehicle.gripper_offset_m + 0.5 * self.m.grasp.engage_height_m), True
        if self.legs.standoff is None:
            dx, dy = obs.position_m[0] - tx, obs.position_m[1] - ty
            norm = math.hypot(dx, dy) or 1.0
            pitch = math.radians(max(self.m.camera.mount_pitch_down_deg, 10.0))
            dist = min(max((self.cruise_z_m - top) / math.tan(pitch), 1.0), 4.0)
            self.legs.standoff = (tx + dx / norm * dist, ty + dy / norm * dist)
        return (self.legs.standoff[0], self.legs.standoff[1], self.cruise_z_m), True

    def camera_yaw(self, obs: Observation, target: Vec3) -> float:
        """Yaw that points the camera at the target; near it the bearing is ill-defined, so keep the last one."""
        if math.dist(obs.position_m[:2], target[:2]) > 1.0 or self.yaw_ref is None:
            bearing = math.atan2(target[1] - obs.position_m[1], target[0] - obs.position_m[0])
            self.yaw_ref = bearing - math.radians(self.m.camera.mount_yaw_deg)
        return self.yaw_ref

    def velocity(self, obs: Observation, goal: Vec3, p_vis: Vec3, c_lock: float, z_safe: float, yaw_ref: float,
                 stats: RunStats) -> ev.VelocitySetpoint:
        """Re-solve (8) at the MPC rate; hold u in between. u is in the yaw frame -> world ENU."""
        c, s = math.cos(obs.yaw_rad), math.sin(obs.yaw_rad)
        vx, vy, vz = obs.velocity_m_s
        if obs.t_s >= self._next_solve_t:
            self._next_solve_t = obs.t_s + 1.0 / self.m.vehicle.mpc_rate_hz - 1e-9
            x0 = [*obs.position_m, obs.yaw_rad, c * vx + s * vy, -s * vx + c * vy, vz, obs.yaw_rate_rad_s]
            params = self.mpc.params_for_goal(x0, goal, yaw_ref, p_vis, c_lock, z_safe, self.obstacles)
            res = self.mpc.solve(x0, params, obs.t_s)
            self._u = np.asarray(res.u, dtype=float) if res.ok else np.zeros(4)
            stats.mpc_solve_s.append(res.solve_time_s)
            self.mpc_row = {"mpc_cost": res.cost, "mpc_solve_ms": res.solve_time_s * 1e3,
                            "mpc_iterations": res.iterations,
                            "mpc_status": str(getattr(res.status, "value", res.status)),
                            "ref_x_m": params.p_ref_m[0], "ref_y_m": params.p_ref_m[1], "ref_z_m": params.p_ref_m[2],
                            "ref_yaw_rad": yaw_ref, "vis_x_m": p_vis[0], "vis_y_m": p_vis[1], "vis_z_m": p_vis[2],
                            "c_lock": c_lock}
        u = self._u
        return ev.VelocitySetpoint((c * u[0] - s * u[1], s * u[0] + c * u[1], float(u[2])), float(u[3]))
