"""The look hover before the final descent (docs/deviations.md): where the vehicle takes its fresh,
close camera fix of the payload, and when it has it. Plain functions of the descent's state."""

from __future__ import annotations

import math
from collections.abc import Callable

from aerocommon.types import Vec3
from gcs.perception.config import MissionCameraConfig
from gcs.planner.estimate_filter import EstimateLowPass
from gcs.planner.observation import Observation
from gcs.planner.phase_state import DescentState

__all__ = ["LOOK_BACK_M", "LOOK_CLEAR_M", "LOOK_S", "LOOK_WAIT_S", "look_point", "looked", "saw_payload"]

# the camera (pitched down) loses the payload under the body, and the estimate drifts (EKF2 bias, cm over
# 10 s): take a fresh, close fix first, hovering with the camera this far from the payload (xy) facing it
# (in view from ~0.2 m at the tare height), until detections came in for LOOK_S
LOOK_BACK_M = 0.35
LOOK_S = 1.5
LOOK_WAIT_S = 8.0  # ... or this long after reaching the look point
LOOK_CLEAR_M = 0.25  # hull clearance to the mission's obstacles the look point needs (else no look hover)


def look_point(camera: MissionCameraConfig, clearance_at: Callable[[tuple[float, float]], float], target: Vec3,
               yaw: float) -> tuple[float, float, float] | None:
    """(x, y, yaw) of the look hover: the camera `LOOK_BACK_M` from the payload, facing it, the heading
    turned by the fewest 45 deg steps that leave `LOOK_CLEAR_M` of hull clearance; None when no heading
    does (a tight space: no look hover, the approach's fix is used)."""
    mx, my = camera.mount_pos_body_m[0], camera.mount_pos_body_m[1]
    for k in (0, 1, -1, 2, -2, 3, -3, 4):
        h = math.remainder(yaw + k * math.pi / 4.0, 2.0 * math.pi)
        c = h + math.radians(camera.mount_yaw_deg)  # the optical axis' azimuth
        x = target[0] - LOOK_BACK_M * math.cos(c) - (mx * math.cos(h) - my * math.sin(h))
        y = target[1] - LOOK_BACK_M * math.sin(c) - (mx * math.sin(h) + my * math.cos(h))
        if clearance_at((x, y)) >= LOOK_CLEAR_M:
            return x, y, h
    return None


def looked(d: DescentState, obs: Observation, lp: EstimateLowPass, yaw_hold: float,
           last_accept_t_s: float | None) -> bool:
    """The look point (`d.look`): reached (its arrival time is noted then), and the camera fixed the
    payload since (`last_accept_t_s`: the tracker's newest accepted detection)."""
    look = d.look
    if look is None:
        return True
    if math.isnan(look.arrived_t_s):
        turned = abs(math.remainder(obs.yaw_rad - yaw_hold, 2.0 * math.pi)) < 0.15
        at = math.dist(lp.position_m[:2], (look.x_m, look.y_m)) < 0.05
        if turned and at and math.hypot(*lp.velocity_xy_m_s) < 0.1:
            look.arrived_t_s = obs.t_s
        return obs.t_s - d.hover_t_s > 2.0 * LOOK_WAIT_S if d.hover_t_s is not None else True
    seen = last_accept_t_s
    return (seen is not None and seen - look.arrived_t_s >= LOOK_S) or obs.t_s - look.arrived_t_s > LOOK_WAIT_S


def saw_payload(d: DescentState, last_accept_t_s: float | None) -> bool:
    """Whether the look (started at `d.hover_t_s`) got a camera fix of the payload. True as well when the
    look cannot tell: the camera never saw anything (no working camera), or the vehicle never reached the
    look point (gusts; it was not looking from where it should): then the approach's fix is used."""
    seen = last_accept_t_s
    look = d.look
    if seen is None or look is None or math.isnan(look.arrived_t_s):
        return True
    return d.hover_t_s is not None and seen >= d.hover_t_s
