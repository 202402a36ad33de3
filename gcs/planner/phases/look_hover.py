"""The look hover before the final descent (docs/deviations.md): where the vehicle takes its fresh,
close camera fix of the payload, and when it has it."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from gcs.planner.observation import Observation

if TYPE_CHECKING:
    from gcs.planner.runner import MissionRunner

__all__ = ["LOOK_BACK_M", "LOOK_CLEAR_M", "LOOK_S", "LOOK_WAIT_S", "look_point", "looked", "saw_payload"]

# the camera (pitched down) loses the payload under the body, and the estimate drifts (EKF2 bias, cm over
# 10 s): take a fresh, close fix first, hovering with the camera this far from the payload (xy) facing it
# (in view from ~0.2 m at the tare height), until detections came in for LOOK_S
LOOK_BACK_M = 0.35
LOOK_S = 1.5
LOOK_WAIT_S = 8.0  # ... or this long after reaching the look point
LOOK_CLEAR_M = 0.25  # hull clearance to the mission's obstacles the look point needs (else no look hover)


def look_point(r: MissionRunner, target: tuple[float, float, float],
               yaw: float) -> tuple[float, float, float] | None:
    """(x, y, yaw) of the look hover: the camera `LOOK_BACK_M` from the payload, facing it, the heading
    turned by the fewest 45 deg steps that leave `LOOK_CLEAR_M` of hull clearance; None when no heading
    does (a tight space: no look hover, the approach's fix is used)."""
    cam = r.m.camera
    mx, my = cam.mount_pos_body_m[0], cam.mount_pos_body_m[1]
    for k in (0, 1, -1, 2, -2, 3, -3, 4):
        h = math.remainder(yaw + k * math.pi / 4.0, 2.0 * math.pi)
        c = h + math.radians(cam.mount_yaw_deg)  # the optical axis' azimuth
        x = target[0] - LOOK_BACK_M * math.cos(c) - (mx * math.cos(h) - my * math.sin(h))
        y = target[1] - LOOK_BACK_M * math.sin(c) - (mx * math.sin(h) + my * math.cos(h))
        clear = r.clearance_at((x, y))
        if clear >= LOOK_CLEAR_M:
            return x, y, h
    return None


def looked(r: MissionRunner, obs: Observation) -> bool:
    """Look point (`r.look` = [x, y, arrival time]): reached, and the camera fixed the payload since."""
    look = r.look
    if look is None:
        return True
    lp = r.estimate_lp
    if math.isnan(look[2]):
        turned = abs(math.remainder(obs.yaw_rad - r.guidance.yaw_hold, 2.0 * math.pi)) < 0.15
        if turned and math.dist(lp.position_m[:2], look[:2]) < 0.05 and math.hypot(*lp.velocity_xy_m_s) < 0.1:
            look[2] = obs.t_s
        return obs.t_s - r.hover_t_s > 2.0 * LOOK_WAIT_S if r.hover_t_s is not None else True
    seen = r.perception.tracker.last_accept_t_s
    return (seen is not None and seen - look[2] >= LOOK_S) or obs.t_s - look[2] > LOOK_WAIT_S


def saw_payload(r: MissionRunner) -> bool:
    """Whether the look (started at `r.hover_t_s`) got a camera fix of the payload. True as well when the
    look cannot tell: the camera never saw anything (no working camera), or the vehicle never reached the
    look point (gusts; it was not looking from where it should): then the approach's fix is used."""
    seen = r.perception.tracker.last_accept_t_s
    look = r.look
    if seen is None or look is None or math.isnan(look[2]):
        return True
    return r.hover_t_s is not None and seen >= r.hover_t_s
