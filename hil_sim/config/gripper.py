"""The ``sim.gripper`` section: coefficients of the UG model, paper eqs. (1)-(3), and the grasp rules.

Read by the model in :mod:`hil_sim.physics.gripper` (which re-exports :class:`UgParams` under its old
name); defaults are the authors' identified force laws (Gazebo plugin, ``shared/reference/ug-model-facts.md``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["UgParams"]


class UgParams(BaseModel):
    """Coefficients of the UG model. Defaults: the authors' identified force laws (Gazebo plugin)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    force_law: Literal["shrinking", "eq1", "blend"] = Field(
        "shrinking", description="contact model: 'shrinking' (ours, default), 'eq1' (paper (1) literally, "
        "x from the open membrane), 'blend' (authors' later plugin: beta F_air + (1-beta) F_imp, shrinking)")
    a1: float = Field(102.87, gt=0, description="F_air = a1 * D[mm] * h(x[m])^a2 coefficient [N/(mm m^a2)], default 102.87")
    a2: float = Field(1.88, gt=0, description="F_air exponent [-], default 1.88")
    a3: float = Field(24868.56, gt=0, description="F_imp = a3 * h(x[m])^a4 coefficient [N/m^a4], default 24868.56")
    a4: float = Field(1.29, gt=0, description="F_imp exponent [-], default 1.29")
    payload_diameter_m: float = Field(0.030, gt=0, description="payload diameter D [m], default 0.030 (the fit uses mm)")
    x_a_u_m: float = Field(0.0408, gt=0, description="x_a^u, full shrinkage / jammed free length [m], default 0.0408")
    travel_m: float = Field(0.060, gt=0, description="membrane travel below the housing when open [m], default 0.060")
    time_constant_s: float = Field(4.3, gt=0, description="T of eq. (2) [s], default 4.3 (paper)")
    closed_threshold: float = Field(0.01, gt=0, lt=1, description="beta at or below: CLOSED, eq. (3) [-], default 0.01")
    open_threshold: float = Field(0.99, gt=0, lt=1, description="beta at or above: OPEN, eq. (3) [-], default 0.99")
    initial_beta: float = Field(1.0, ge=0, le=1, description="beta at start [-], default 1.0 (open)")
    hold_per_activation: float = Field(6.0, gt=0, description="holding force per activation force [N/N], default 6 (15 N at 2.5 N)")
    holding_force_max_n: float = Field(22.8, gt=0, description="holding force cap [N], default 22.8 (15 N + 52 %)")
    min_activation_force_n: float = Field(0.5, ge=0, description="mean activation force needed to grasp [N], default 0.5")
    membrane_mass_kg: float = Field(0.11, gt=0, description="mass of the moving membrane/disk [kg], default 0.11")
    contact_debounce_s: float = Field(0.01, ge=0, description="contact counts as lost after this long without [s], default 0.01")

    @model_validator(mode="after")
    def _check_consistent(self) -> UgParams:
        if self.closed_threshold >= self.open_threshold:
            msg = (f"UgParams: closed_threshold must be < open_threshold "
                   f"(got {self.closed_threshold} >= {self.open_threshold})")
            raise ValueError(msg)
        if self.x_a_u_m >= self.travel_m:
            msg = f"UgParams: x_a_u_m must be < travel_m (got {self.x_a_u_m} >= {self.travel_m})"
            raise ValueError(msg)
        return self
