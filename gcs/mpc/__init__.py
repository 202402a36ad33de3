"""The MPC trajectory generator of the paper (eqs. (4)-(31), (42)-(48)): sans-IO, one call per tick.

Usage (the mission calls this every control tick, on vehicle time)::

    from gcs.mpc import TrajectoryMpc, MpcConfig, Ellipse

    mpc = TrajectoryMpc(MpcConfig(), solver="panoc")          # compiles once, then cached
    x0 = [x, y, z, yaw, vx_b, vy_b, vz_b, yaw_rate]          # ENU position/yaw, body velocities
    params = mpc.params_for_goal(x0, goal_m=(gx, gy, gz), yaw_ref_rad=yaw_ref,
                                 p_vis_m=payload_enu, c_lock=1.0, z_safe_m=0.5,
                                 obstacles=[Ellipse(x, y, sx, sy), ...])
    res = mpc.solve(x0, params, t_s)                           # MpcResult, never None
    if res.ok: send body-frame velocity setpoint res.u          # (vx, vy, vz) FLU heading frame, yaw rate CCW
    else: hover (res.u is zero)

Frames: world ENU, yaw from +x counter-clockwise. The inputs u (and the velocity states) are in the
yaw-rotated body frame (x forward, y left, z up; roll/pitch ignored): for PX4 body FRD negate y, z and
the yaw rate. ``params_for_goal`` applies carrot chasing (44)-(47) and picks the N_o nearest obstacles
inflated by ``config.body_radius_m``; set ``z_safe_m=FUNNEL_OFF_Z_SAFE_M`` to disable the grasp funnel,
``c_lock=0`` to drop the perception cost and track ``yaw_ref_rad`` instead.

Warm start: each solve starts from the previous plan shifted by the elapsed vehicle time; call
``mpc.reset()`` after a discontinuity (mode change, re-plan from scratch). Status: "converged",
"capped" (iteration/time cap, usable) or "failed" (u = 0, hover). Caps and tolerances live in
``MpcConfig.solver`` (``max_time_s`` 20 ms by default; raise it for lockstep runs).
The compiled PANOC problem is cached under ``$AEROGRASP_CACHE_DIR`` (default ``~/.cache/aerograsp``),
keyed on a hash of the formulation; the first build of a new formulation takes 10-60 s.
The camera mount in ``MpcConfig.camera`` (default: body -y, pitched down 30 deg) must match the
vehicle's real camera for the perception cost to mean anything.
"""

from .build_cache import MpcBuildError, cache_dir
from .carrot import Carrot, carrot
from .config import (
    GraspWeights,
    ModelGains,
    MpcCameraConfig,
    MpcConfig,
    PerceptionWeights,
    RepulsionWeights,
    SolverOptions,
    TrackingWeights,
)
from .obstacles import Ellipse, distance_to_ellipse, select_obstacles
from .params import FUNNEL_OFF_Z_SAFE_M, MpcParams, pack_params
from .solver import SolveStatus
from .trajectory import MpcResult, TrajectoryMpc

__all__ = [
    "FUNNEL_OFF_Z_SAFE_M",
    "MpcCameraConfig",
    "Carrot",
    "Ellipse",
    "GraspWeights",
    "ModelGains",
    "MpcBuildError",
    "MpcConfig",
    "MpcParams",
    "MpcResult",
    "PerceptionWeights",
    "RepulsionWeights",
    "SolveStatus",
    "SolverOptions",
    "TrackingWeights",
    "TrajectoryMpc",
    "cache_dir",
    "carrot",
    "distance_to_ellipse",
    "pack_params",
    "select_obstacles",
]
