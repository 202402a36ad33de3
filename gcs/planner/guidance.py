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
yaw frame and goes out as a world ENU velocity. Each solve's predicted states wait for the tick's
output (`take_prediction`, shown by the live view); its figures for the signal table are `mpc_row`. `hold_velocity` is the simple P-law used near the
ground (take-off, lift, drop-off, landing).

Tight spaces (issue 11): the obstacle cost vanishes `mpc.repulsion.margin_m` outside each ellipse
inflated by r_B. Once the camera has confirmed the payload, an obstacle whose inflated ellipse (plus
that margin) still covers it is inflated less for the rest of the approach and the descent, just
enough that the payload is free of cost, but the hull (`mpc.hull_radius_m`, default r_B) must clear
the obstacle's ellipse itself: if it cannot, `descent_blocked` says so (obstacle, distance, hull
radius) and the mission aborts at once instead of hovering beside the obstacle.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerocommon.types import Vec3
from gcs.mission.schema import Mission
from gcs.mpc import Ellipse, TrajectoryMpc, distance_to_ellipse
from gcs.perception import PerceptionPipeline
from gcs.planner import events as ev
from gcs.planner.observation import Observation
from gcs.planner.search import Search
from gcs.planner.stats import RunStats
from gcs.planner.tick import MpcPrediction

__all__ = ["Guidance", "LegProgress", "hold_velocity"]


@dataclass(slots=True)
class LegProgress:
    """Progress along one leg; reset when a new leg starts."""

    leg: int = 0  # index of the next via point (== len(via) on the final leg)
    near_since: float | None = None  # at the stand-off point, payload still unseen, since
    lost_since: float | None = None  # confirmed payload without a current detection, since
    standoff: tuple[float, float] | None = None  # where the camera looks from before the payload is seen
    exit_xy: tuple[float, float] | None = None  # transit: the point it backs off to from an obstacle first
    exit_t_s: float = 0.0  # ... since
    exit_done: bool = False  # ... reached, given up, or not needed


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
        self._prediction: MpcPrediction | None = None  # a solve's predicted states not taken yet
        self._next_solve_t = -math.inf
        self._u = np.zeros(4)
        # link round trip (TIMESYNC) the MPC predicts its start state over: a slow radio's 0.25 s
        # loop delay makes the funnel entry limit-cycle otherwise (issue 25, docs/deviations.md)
        self.loop_delay_s = 0.0
        self.estimate_accuracy_m = 0.0  # the estimator's 1-sigma horizontal accuracy at preflight (0: unknown)
        self.search: Search | None = None  # the payload search under way (approach, final leg; issue 25)
        self._u_hist: deque[tuple[float, tuple[float, float, float, float]]] = deque()
        self._payload_xy: tuple[float, float] | None = None  # confirmed payload the MPC is sent to, if any
        self._near_cache: tuple[tuple[float, float], list[Ellipse]] | None = None

    def take_prediction(self) -> MpcPrediction | None:
        """The predicted states of the newest solve since the last call (None: no solve since)."""
        out, self._prediction = self._prediction, None
        return out

    def forget_mpc_row(self) -> None:
        """Force mode: the solve before it is stale for the signal table once trajectory mode resumes."""
        self.mpc_row = {}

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
        self._payload_xy = None
        goal = self._next_via(obs, via)
        return (goal, False) if goal is not None else (end, True)

    def approach_goal(self, obs: Observation, perception: PerceptionPipeline) -> tuple[Vec3, bool]:
        """(MPC goal, on the final leg) of the approach: via points, then the stand-off or the funnel top."""
        self._payload_xy = None
        goal = self._next_via(obs, self.m.route.approach_via_m)
        if goal is not None:
            return goal, False
        (tx, ty, _), confirmed = self.target(perception)
        top = self.m.payload.position_m[2]
        if confirmed:
            self.legs.standoff = None
            self._payload_xy = (tx, ty)
            return (tx, ty, top + self.m.vehicle.gripper_offset_m + 0.5 * self.m.grasp.engage_height_m), True
        if self.legs.standoff is None:
            dx, dy = obs.position_m[0] - tx, obs.position_m[1] - ty
            norm = math.hypot(dx, dy) or 1.0
            pitch = math.radians(max(self.m.camera.mount_pitch_down_deg, 10.0))
            dist = min(max((self.cruise_z_m - top) / math.tan(pitch), 1.0), 4.0)
            self.legs.standoff = (tx + dx / norm * dist, ty + dy / norm * dist)
        return (self.legs.standoff[0], self.legs.standoff[1], self.cruise_z_m), True

    @property
    def hull_radius_m(self) -> float:
        cfg = self.mpc.config
        return cfg.hull_radius_m if cfg.hull_radius_m is not None else cfg.body_radius_m

    def descent_blocked(self, target: Vec3) -> str | None:
        """Why the hull cannot descend onto the payload at `target` (nearest offending obstacle), or None."""
        hull = self.hull_radius_m
        worst: tuple[float, int] | None = None
        for i, o in enumerate(self.obstacles):
            d = distance_to_ellipse(o, target[0], target[1])
            if d < hull and (worst is None or d < worst[0]):
                worst = (d, i)
        if worst is None:
            return None
        d, i = worst
        name = (self.m.obstacles[i].name if i < len(self.m.obstacles) else "") or f"#{i}"
        where = "inside" if d < 0.0 else f"{d:.2f} m from"
        return (f"approach: the camera puts the payload at ({target[0]:.2f}, {target[1]:.2f}) m, {where} obstacle "
                f"{name}; the hull radius is {hull:.2f} m, so the vehicle cannot descend onto it")

    def mpc_obstacles(self) -> list[Ellipse]:
        """The obstacles for the next solve: near a confirmed payload, inflated only as far as it stays free.

        Obstacles come un-inflated; `params_for_goal` adds r_B. An obstacle whose inflated ellipse
        grown by the cost's margin covers the payload is pre-shrunk so that, after r_B, its effective
        inflation r_eff leaves the payload 2 cm outside that margin (bisection on r_eff in [0, r_B]).
        """
        if self._payload_xy is None:
            return self.obstacles
        key = (round(self._payload_xy[0], 2), round(self._payload_xy[1], 2))
        if self._near_cache is not None and self._near_cache[0] == key:
            return self._near_cache[1]
        cfg = self.mpc.config
        r_b, reach = cfg.body_radius_m, cfg.repulsion.margin_m + 0.02
        px, py = self._payload_xy
        out: list[Ellipse] = []
        for o in self.obstacles:
            if o.inflated(r_b + reach).value(px, py) >= 1.0:
                out.append(o)
                continue
            lo, hi = 0.0, r_b  # value(lo) >= 1 wanted; value decreases as the inflation grows
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if o.inflated(mid + reach).value(px, py) >= 1.0 else (lo, mid)
            shrink = r_b - lo
            out.append(Ellipse(o.x_m, o.y_m, max(o.sx_m - 2.0 * shrink, 0.02), max(o.sy_m - 2.0 * shrink, 0.02)))
        self._near_cache = (key, out)
        return out

    def camera_yaw(self, obs: Observation, target: Vec3) -> float:
        """Yaw that points the camera at the target; near it the bearing is ill-defined, so keep the last one."""
        if math.dist(obs.position_m[:2], target[:2]) > 1.0 or self.yaw_ref is None:
            bearing = math.atan2(target[1] - obs.position_m[1], target[0] - obs.position_m[0])
            self.yaw_ref = bearing - math.radians(self.m.camera.mount_yaw_deg)
        return self.yaw_ref

    def _predicted(self, t_s: float, x0: list[float]) -> list[float]:
        """Smith predictor: the start state one loop delay h ahead, on eq. (7) driven by the commands
        already on their way (issued in [t - h, t), each acting h after it was sent), never the new one."""
        h = self.loop_delay_s
        model = self.mpc.config.model
        hist = self._u_hist
        while len(hist) > 1 and hist[1][0] <= t_s - h:
            hist.popleft()
        x = list(x0)
        n = max(1, round(h / 0.02))
        dt = h / n
        for j in range(n):
            t_sent = t_s - h + j * dt
            u = next((c for t_c, c in reversed(hist) if t_c <= t_sent + 1e-9), (0.0, 0.0, 0.0, 0.0))
            for i in range(4):
                x[4 + i] += (1.0 - math.exp(-dt / model.tau_s[i])) * (model.k[i] * u[i] - x[4 + i])
            c, s = math.cos(x[3]), math.sin(x[3])
            x[0] += (c * x[4] - s * x[5]) * dt
            x[1] += (s * x[4] + c * x[5]) * dt
            x[2] += x[6] * dt
            x[3] += x[7] * dt
        return x

    def velocity(self, obs: Observation, goal: Vec3, p_vis: Vec3, c_lock: float, z_safe: float, yaw_ref: float,
                 stats: RunStats) -> ev.VelocitySetpoint:
        """Re-solve (8) at the MPC rate; hold u in between. u is in the yaw frame -> world ENU."""
        c, s = math.cos(obs.yaw_rad), math.sin(obs.yaw_rad)
        vx, vy, vz = obs.velocity_m_s
        if obs.t_s >= self._next_solve_t:
            self._next_solve_t = obs.t_s + 1.0 / self.m.vehicle.mpc_rate_hz - 1e-9
            x0 = [*obs.position_m, obs.yaw_rad, c * vx + s * vy, -s * vx + c * vy, vz, obs.yaw_rate_rad_s]
            if self.loop_delay_s > 0.0:
                x0 = self._predicted(obs.t_s, x0)
            params = self.mpc.params_for_goal(x0, goal, yaw_ref, p_vis, c_lock, z_safe, self.mpc_obstacles())
            res = self.mpc.solve(x0, params, obs.t_s)
            self._prediction = MpcPrediction(res.t_s, res.X)
            self._u = np.asarray(res.u, dtype=float) if res.ok else np.zeros(4)
            self._u_hist.append((obs.t_s, (float(self._u[0]), float(self._u[1]), float(self._u[2]),
                                           float(self._u[3]))))
            stats.mpc_solve_s.append(res.solve_time_s)
            self.mpc_row = {"mpc_cost": res.cost, "mpc_solve_ms": res.solve_time_s * 1e3,
                            "mpc_iterations": res.iterations,
                            "mpc_status": str(getattr(res.status, "value", res.status)),
                            "ref_x_m": params.p_ref_m[0], "ref_y_m": params.p_ref_m[1], "ref_z_m": params.p_ref_m[2],
                            "ref_yaw_rad": yaw_ref, "vis_x_m": p_vis[0], "vis_y_m": p_vis[1], "vis_z_m": p_vis[2],
                            "c_lock": c_lock}
        u = self._u
        return ev.VelocitySetpoint((c * u[0] - s * u[1], s * u[0] + c * u[1], float(u[2])), float(u[3]))
