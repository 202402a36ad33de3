"""The map's static layer, built once per flight: what the MPC knows, plus the simulator's solids.

Everything is world ENU in metres. The obstacles are the mission's ellipses exactly as the MPC sees
them (before the body-radius inflation, which is drawn as a dashed outline); the simulator's solids
(boxes, cylinders) are shown only when the caller passes them (the composition root for a simulated
flight, `gcs.view.replay` for the replay of one), never used for anything but drawing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcs.mission.schema import Mission

__all__ = ["scene_from_mission", "solids_from_sim_section"]


def solids_from_sim_section(sim: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """The `sim.world.obstacles` of a mission file's raw `sim:` mapping as map solids.

    Box: {shape: box, name, x, y, sx, sy, yaw, z_top}; cylinder: {shape: cylinder, name, x, y, r, z_top}.
    Malformed entries are skipped (this is drawing, the simulator validates its own world).
    """
    out: list[dict[str, Any]] = []
    world = (sim or {}).get("world") or {}
    for o in world.get("obstacles") or ():
        try:
            x, y, z = (float(v) for v in o["position_m"])
            rgba = o.get("color_rgba", (0.6, 0.6, 0.6, 1.0))
            colour = "#%02x%02x%02x" % tuple(int(255 * min(max(float(c), 0.0), 1.0)) for c in rgba[:3])
            if o.get("shape", "box") == "box":
                sx, sy, sz = (float(v) for v in o["size_m"])
                out.append({"shape": "box", "name": str(o.get("name", "box")), "x": x, "y": y, "sx": sx, "sy": sy,
                            "yaw": float(o.get("yaw_rad", 0.0)), "z_top": z + 0.5 * sz, "color": colour})
            elif o.get("shape") == "cylinder":
                out.append({"shape": "cylinder", "name": str(o.get("name", "cylinder")), "x": x, "y": y,
                            "r": float(o["radius_m"]), "z_top": z + 0.5 * float(o["height_m"]), "color": colour})
        except (KeyError, TypeError, ValueError):
            continue
    return out


def _bounds(points: Iterable[tuple[float, float]], margin_m: float = 1.5) -> list[float]:
    xs, ys = zip(*points, strict=True)
    return [min(xs) - margin_m, min(ys) - margin_m, max(xs) + margin_m, max(ys) + margin_m]


def scene_from_mission(mission: Mission, solids: list[dict[str, Any]] | None = None, *,
                       live: bool = True, control: bool = False) -> dict[str, Any]:
    """The `scene` message: obstacles, solids, payload prior, drop-off, home, route, funnel.

    Args:
        mission: the validated mission.
        solids: the simulator's solids (see solids_from_sim_section) or None.
        live: a flight (True) or a replay (False).
        control: the server accepts operator commands (with the token).
    """
    m = mission
    obstacles = [{"name": o.name, "x": o.center_m[0], "y": o.center_m[1], "a": o.semi_axes_m[0], "b": o.semi_axes_m[1]}
                 for o in m.obstacles]
    home = list(m.home.position_m)
    p = m.payload
    drop = {"x": m.dropoff.center_m[0], "y": m.dropoff.center_m[1], "r": m.dropoff.radius_m}
    funnel_r = float(m.mpc.grasp.funnel_radius_m)
    pts = [(home[0], home[1]), (p.position_m[0], p.position_m[1]), (drop["x"], drop["y"])]
    for o in m.obstacles:  # each ellipse's bounding box
        (cx, cy), (a, b) = o.center_m, o.semi_axes_m
        pts += [(cx - a, cy - b), (cx + a, cy + b)]
    route = m.route
    return {
        "type": "scene", "mission": m.name, "description": m.description, "live": live, "control": control,
        "obstacles": obstacles, "solids": list(solids or []), "body_radius_m": m.vehicle.body_radius_m,
        "home": home, "home_yaw_rad": m.home.yaw_rad,
        "payload": {"x": p.position_m[0], "y": p.position_m[1], "z": p.position_m[2], "uncertainty_m": p.uncertainty_m,
                    "diameter_m": p.size_m[0], "color": p.color},
        "dropoff": drop, "funnel_radius_m": funnel_r if math.isfinite(funnel_r) else None,
        "route": {"approach": [list(v) for v in route.approach_via_m], "transit": [list(v) for v in route.transit_via_m],
                  "return": [list(v) for v in route.return_via_m]},
        "nominal_force_n": m.grasp.nominal_force_n,
        "camera": {"width_px": m.camera.width_px, "height_px": m.camera.height_px},
        "bounds": _bounds(pts),
    }
