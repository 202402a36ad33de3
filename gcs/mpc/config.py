"""MPC configuration: horizon, model (Table 1), weights (Table 3), bounds, camera, solver.

Every number the OCP uses lives here, so a mission YAML can override it and the compiled-problem
cache can be keyed on it. Defaults reproduce the paper's numerical validation with the readings in
docs/deviations.md.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.frames import camera_to_body_rotation

__all__ = [
    "MpcCameraConfig",
    "GraspWeights",
    "ModelGains",
    "MpcConfig",
    "PerceptionWeights",
    "RepulsionWeights",
    "SolverOptions",
    "TrackingWeights",
]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


class ModelGains(BaseModel):
    """First-order velocity model (6) with the identified gains and time constants (Table 1)."""

    model_config = _FROZEN

    k: tuple[float, float, float, float] = Field(
        (1.0, 1.0, 1.0, 1.0), description="gains k_i (x, y, z, yaw) [-]; default Table 1: all 1.0"
    )
    tau_s: tuple[float, float, float, float] = Field(
        (0.51, 0.51, 0.40, 0.54),
        description="time constants tau_i (x, y, z, yaw) [s]; default Table 1: (0.51, 0.51, 0.40, 0.54)",
    )

    @model_validator(mode="after")
    def _positive(self) -> ModelGains:
        if min(self.tau_s) <= 0.0:
            msg = f"ModelGains.tau_s: every time constant must be > 0 s (got {self.tau_s})"
            raise ValueError(msg)
        return self


class PerceptionWeights(BaseModel):
    """Perception cost (10)-(18), Table 3 row 1 with the readings of the notes."""

    model_config = _FROZEN

    k_s1: float = Field(1.0, description="FoV-ellipse sigmoid steepness (15) [-]; default 1")
    k_g1: float = Field(5.0, description="FoV-ellipse sigmoid gain (15) [-]; default 5")
    k_s2: float = Field(30.0, description="behind-camera sigmoid steepness (16) [1/m]; default 30")
    k_g2: float = Field(5.0, description="cost level with the target behind the camera (16) [-]; default 5 = k_g1")
    k_s3: float = Field(1.0, description="bias pulse steepness (17) [1/m^2]; default 1")
    k_g3: float = Field(20.0, description="bias pulse gain (17) [-]; default 20")
    k_g_quad: float = Field(1.0, description="quadratic-term gain k_g in (17) [1/m^2]; default 1")
    k_p: float = Field(1.0, description="perception weight k_P (18) [-]; default 1")
    sp_k_s: float = Field(80.0, description="singularity-conditioning pulse steepness (13b) [1/m]; default 80")
    sp_k_g: float = Field(0.05, description="singularity-conditioning pulse gain (13b) [m]; default 0.05")


class TrackingWeights(BaseModel):
    """Tracking cost (19)-(23), Table 3 row 2."""

    model_config = _FROZEN

    k_t1: float = Field(10.0, description="position error weight k_T1 [1/m^2]; default 10")
    k_t2: float = Field(20.0, description="speed-profile error weight k_T2 [s^2/m^2]; default 20")
    k_t3: float = Field(10.0, description="yaw-rate weight k_T3 [s^2/rad^2]; default 10")
    k_t4: float = Field(100.0, description="heading error weight k_T4 [-]; default 100")
    speed_eps: float = Field(1e-6, description="smoothing inside ||v|| of (22b) [m^2/s^2]; default 1e-6")


class GraspWeights(BaseModel):
    """Grasping funnel (24)-(27), Table 3 row 3 with k_s5 from (26)."""

    model_config = _FROZEN

    k_g1: float = Field(50.0, description="altitude penalty weight k_G1 [-]; default 50")
    k_g2: float = Field(1.0, description="altitude penalty quadratic gain k_G2 [1/m^2]; default 1")
    k_g3: float = Field(80.0, description="speed penalty near the target k_G3 [s^2/m^2]; default 80")
    k_s4: float = Field(20.0, description="safety-altitude sigmoid steepness (24) [1/m]; default 20")
    k_g4: float = Field(1.0, description="safety-altitude sigmoid gain (24) [-]; default 1")
    funnel_radius_m: float = Field(
        0.1, description="funnel radius r that sets k_s5 via (26) [m]; default 0.1 (k_s5 = 176.27)"
    )
    k_g5: float = Field(1.0, description="funnel pulse gain (25) [-]; default 1")

    @property
    def k_s5(self) -> float:
        """(26): 1 - pulse(r^2, k_s, 1) = 0.5  <=>  sech^2(k_s r^2 / 2) = 0.5."""
        return 2.0 * math.acosh(math.sqrt(2.0)) / self.funnel_radius_m**2


class RepulsionWeights(BaseModel):
    """Ellipse repulsion (28)-(31), Table 3 row 4, or the margin form (zero beyond a margin)."""

    model_config = _FROZEN

    k_r: float = Field(1.0, description="repulsion weight k_R (31) [-]; default 1")
    k_s6: float = Field(1.0, description="repulsion sigmoid steepness (29) [-]; default 1")
    k_g6: float = Field(20.0, description="repulsion sigmoid gain (29) [-]; default 20")
    k_s_inside: float = Field(20.0, description="gate of the inside-only quadratic term (30) [-]; default 20")
    form: Literal["margin", "paper"] = Field(
        "margin",
        description="'margin': quadratic penalty that is exactly 0 beyond margin_m outside the inflated "
        "ellipse (corridors stay open); 'paper': the soft sigmoid (29)/(30) with its wide reach; default margin",
    )
    margin_m: float = Field(
        0.15, description="margin form: reach of the cost beyond the inflated ellipse [m]; default 0.15", gt=0.0
    )
    k_margin: float = Field(
        20.0, description="margin form: cost per stage on the inflated ellipse's minor-axis vertex [-]; default 20",
        gt=0.0,
    )


class MpcCameraConfig(BaseModel):
    """Camera field of view and mounting (the paper gives neither mount nor offset)."""

    model_config = _FROZEN

    fov_h_deg: float = Field(69.0, description="horizontal FoV alpha_h [deg]; default 69 (D435 RGB)")
    fov_v_deg: float = Field(42.0, description="vertical FoV alpha_v [deg]; default 42 (D435 RGB)")
    mount_yaw_deg: float = Field(
        -90.0, description="optical-axis azimuth in the body, 0 = forward, -90 = body -y [deg]; default -90"
    )
    mount_pitch_down_deg: float = Field(30.0, description="optical axis below the body xy plane [deg]; default 30")
    offset_body_m: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="camera origin in body FLU [m]; default (0, 0, 0)"
    )

    @property
    def half_tan_h(self) -> float:
        """tan(alpha_h / 2): the |s_x| bound."""
        return math.tan(math.radians(self.fov_h_deg) / 2.0)

    @property
    def half_tan_v(self) -> float:
        """tan(alpha_v / 2): the |s_y| bound."""
        return math.tan(math.radians(self.fov_v_deg) / 2.0)

    def rotation_body_cam(self) -> NDArray[np.float64]:
        """R_BC: optical-frame axes (x right, y down, z forward) in body FLU."""
        return camera_to_body_rotation(self.mount_yaw_deg, self.mount_pitch_down_deg)


class SolverOptions(BaseModel):
    """Solver caps and tolerances (PANOC via alpaqa, IPOPT via CasADi)."""

    model_config = _FROZEN

    panoc_tolerance: float = Field(1e-4, description="alpaqa ApproxKKT tolerance [-]; default 1e-4")
    panoc_max_iter: int = Field(1000, description="PANOC iteration cap [-]; default 1000", ge=1)
    panoc_lbfgs_memory: int = Field(30, description="L-BFGS memory [-]; default 30 (10 doubles the c_lock-fade tail)", ge=1)
    max_time_s: float = Field(0.02, description="solve time cap for PANOC [s]; default 0.02", gt=0.0)
    ipopt_tol: float = Field(1e-6, description="IPOPT tol [-]; default 1e-6")
    ipopt_max_iter: int = Field(500, description="IPOPT iteration cap [-]; default 500", ge=1)
    ipopt_max_time_s: float = Field(5.0, description="IPOPT wall-time cap [s]; default 5", gt=0.0)
    warm_start: bool = Field(True, description="start from the shifted previous solution; default true")


class MpcConfig(BaseModel):
    """Everything the trajectory MPC needs. Defaults: the paper's N = 26 (48), Ts = 0.1 s, N_o = 2."""

    model_config = _FROZEN

    horizon: int = Field(26, description="number of stages N (48) [-]; default 26", ge=2)
    ts_s: float = Field(0.1, description="sampling time T_s [s]; default 0.1", gt=0.0)
    n_obstacles: int = Field(2, description="obstacle slots N_o in z (5) [-]; default 2", ge=0)
    model: ModelGains = Field(default_factory=ModelGains, description="model (6), Table 1")
    perception: PerceptionWeights = Field(default_factory=PerceptionWeights, description="(10)-(18)")
    tracking: TrackingWeights = Field(default_factory=TrackingWeights, description="(19)-(23)")
    grasp: GraspWeights = Field(default_factory=GraspWeights, description="(24)-(27)")
    repulsion: RepulsionWeights = Field(default_factory=RepulsionWeights, description="(28)-(31)")
    q_u: tuple[float, float, float, float] = Field(
        (10.0, 10.0, 10.0, 10.0), description="control effort weights diag(Q_u) (43) [-]; default 10 each"
    )
    u_max_m_s: float = Field(1.0, description="bound on |u_x|, |u_y|, |u_z| [m/s]; default 1", gt=0.0)
    u_max_yaw_rad_s: float = Field(1.0, description="bound on |u_yaw| [rad/s]; default 1", gt=0.0)
    v_max_m_s: float = Field(0.5, description="carrot-chasing speed v_max (44c) [m/s]; default 0.5", gt=0.0)
    body_radius_m: float = Field(
        0.3, description="body radius r_B added to each obstacle semi-axis [m]; default 0.3", ge=0.0
    )
    hull_radius_m: float | None = Field(
        None, description="the hull's real radius (arms + props) [m]: a payload closer than this to an obstacle "
        "ellipse cannot be reached; within r_B the final descent uses it instead of r_B; default None = r_B",
        gt=0.0,
    )
    camera: MpcCameraConfig = Field(default_factory=MpcCameraConfig, description="FoV and mount")
    solver: SolverOptions = Field(default_factory=SolverOptions, description="caps and tolerances")
    solver_name: Literal["panoc", "ipopt"] = Field("panoc", description="default solver; default panoc")

    @property
    def w_max_m(self) -> float:
        """(44c): the farthest the carrot may be, N * T_s * v_max."""
        return self.horizon * self.ts_s * self.v_max_m_s

    @property
    def n_params(self) -> int:
        """Length of P = (x_init (8), z (11 + 4 N_o)) of (5)."""
        return 8 + 11 + 4 * self.n_obstacles
