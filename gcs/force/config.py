"""Configuration of the force-control subsystem: the thrust map and the controller (Table 2 defaults)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.constants import STANDARD_GRAVITY_M_S2

__all__ = ["ForceControlConfig", "ThrustMapConfig"]


class ThrustMapConfig(BaseModel):
    """u_T [N] -> the autopilot's normalised thrust (SET_ATTITUDE_TARGET) for a level vehicle.

    The delivered thrust is F_max x `gcs.force.thrust_model.ThrustCurve(thr_mdl_fac, rotor_curve_factor)`
    of the command (linear when the rotors' curve is what PX4's THR_MDL_FAC says). F_max is
    ``max_thrust_n`` when known (thrust stand, or the two-hover fit), else the hover point: the hover
    thrust (measured in flight, or `gcs.autopilot.ParamKey.HOVER_THRUST`, PX4 MPC_THR_HOVER) of the
    vehicle of ``empty_mass_kg`` gives m g0 (both describe the propulsion, not the payload).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    empty_mass_kg: float = Field(1.84, gt=0, description="vehicle mass without payload [kg], default 1.84")
    hover_thrust: float = Field(0.5, gt=0, lt=1, description="normalised hover thrust of the empty vehicle [-], default 0.5")
    max_thrust_n: float | None = Field(None, gt=0, description="total thrust at command 1.0 [N]; default None (use hover_thrust)")
    thr_mdl_fac: float = Field(0.0, ge=0, le=1, description="PX4 THR_MDL_FAC read from the vehicle [-], default 0 (PX4's)")
    rotor_curve_factor: float | None = Field(None, ge=0, le=1, description="the rotors' true curve k [-] (thrust stand); "
                                             "default None: THR_MDL_FAC is right (thrust linear in the command)")
    min_thrust: float = Field(0.05, ge=0, lt=1, description="lowest normalised command sent [-], default 0.05")
    max_thrust: float = Field(0.95, gt=0, le=1, description="highest normalised command sent [-], default 0.95")

    @model_validator(mode="after")
    def _check(self) -> ThrustMapConfig:
        if self.min_thrust >= self.max_thrust:
            msg = f"ThrustMapConfig: min_thrust must be < max_thrust (got {self.min_thrust} >= {self.max_thrust})"
            raise ValueError(msg)
        return self


class ForceControlConfig(BaseModel):
    """Force tracker (41), sliding-mode altitude tracker (35)-(40), contact and close logic."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # SMC (40), Table 2
    c: float = Field(3.0, gt=0, description="sliding-surface slope c [1/s], default 3 (Table 2)")
    eta: float = Field(4.0, gt=0, description="reaching-law gain eta [m/s^2], default 4 (Table 2)")
    epsilon: float = Field(0.8, gt=0, description="boundary-layer width epsilon of sat(s/epsilon) [m/s], default 0.8 (Table 2)")
    switching: Literal["sat", "sign"] = Field("sat", description="sat (38) or sign (37) reaching law, default sat")
    # force tracker (41), Table 2
    k_p: float = Field(0.03, gt=0, description="force-tracker proportional gain k_p [m/N], default 0.03 (Table 2)")
    k_i: float = Field(0.05, gt=0, description="force-tracker integral gain k_i [m/(N s)], default 0.05 (Table 2)")
    nominal_force_n: float = Field(2.0, gt=0, description="activation force to track [N], default 2")
    z_ref_min_m: float = Field(-0.06, description="lowest penetration reference (above contact) [m], default -0.06 (the estimate's altitude drifts ~3-4 cm in the ~20 s of jamming)")
    z_ref_max_m: float = Field(0.08, gt=0, description="deepest penetration reference [m], default 0.08")
    # while jamming: the contact goes rigid (docs/deviations.md "Force law while jamming")
    contact_law: Literal["position", "direct_after_close", "direct"] = Field(
        "direct_after_close", description="the law in contact: 'position': (41) -> z_ref -> (40) to the end, as printed; "
        "'direct_after_close': the printed law until CLOSE, then the direct law; 'direct': from first contact, "
        "u = m g0 - lambda f_m - (1 - lambda) f_ref - w - m d v_z with w' = k_i (f_ref - f_m), no altitude feedback "
        "(an altitude estimate's drift sets the force of (40), which is undetermined on the jammed membrane's hard "
        "stop); default direct_after_close (docs/deviations.md 'Force law in contact')")
    jam_cancel: float = Field(0.3, ge=0, lt=1, description="direct law: lambda, the fraction of the measured force "
                              "cancelled as (40) does [-], default 0.3 (1 - lambda of the contact's stiffness is "
                              "felt, so the force is determined on a hard stop; measured best of 0.3/0.5 in the "
                              "force scenario and the pybullet jamming test)")
    jam_k_i: float = Field(1.0, gt=0, description="direct law: integral gain on f_ref - f_m [1/s], default 1 "
                           "(on a hard stop the force error decays with tau (1 - lambda) / k_i = 0.7 s)")
    jam_damping: float = Field(3.0, ge=0, description="direct law: vertical-speed damping d [1/s], default 3")
    # beta-announced anticipation (see docs/deviations.md)
    shrink_feedforward_m: float = Field(0.0408, ge=0, description="membrane retraction at beta = 0 fed forward as penetration [m], default 0.0408 (x_a^u); 0 disables")
    feedforward_fade_by_stiffness: bool = Field(True, description="fade the shrink feed-forward by stiffness_ref / measured stiffness (stops it once the jammed filler carries the load), default True")
    feedforward_gate_n: float = Field(0.1, gt=0, description="the shrink feed-forward fades out as the filtered force exceeds nominal by this [N], default 0.1 (keeps it from pushing when the model is wrong)")
    feedforward_rate: bool = Field(True, description="also feed the shrink feed-forward's rate to the SMC as dz_r/dt, default True")
    stiffness_gain_scheduling: bool = Field(False, description="also scale k_p, k_i by stiffness_ref / measured stiffness, default False (not needed with Table 2 on our UG model)")
    stiffness_window: int = Field(20, ge=3, description="samples in the stiffness regression window [-], default 20 (0.2 s at 100 Hz)")
    stiffness_ref_n_m: float = Field(190.0, gt=0, description="stiffness Table 2's gains suit (fluidized UG at 2 N) [N/m], default 190")
    # contact (Remark 2)
    contact_threshold_n: float = Field(0.05, gt=0, description="delta: contact when f_m > delta and df_m/dt > 0 [N], default 0.05")
    approach_speed_m_s: float = Field(0.1, gt=0, description="descent speed held until contact [m/s], default 0.1")
    # steady state -> CLOSE
    c_e1_n: float = Field(0.05, gt=0, description="c_e1: |e_f| below this [N], default 0.05")
    c_e2_n_s: float = Field(0.3, gt=0, description="c_e2: |de_f/dt| below this [N/s], default 0.3")
    steady_hold_s: float = Field(0.2, ge=0, description="steady state must hold this long before CLOSE [s], default 0.2")
    min_contact_s: float = Field(0.5, ge=0, description="no CLOSE earlier than this after contact [s], default 0.5")
    steady_window_s: float = Field(1.5, ge=0, description="also CLOSE when the force is steady on average over this window [s] (gusts); default 1.5, 0 disables")
    steady_window_std_n: float = Field(0.25, gt=0, description="... with a spread (std) below this [N], default 0.25")
    steady_patience_s: float = Field(
        8.0, ge=0, description="after this long in contact [s], also CLOSE when the force is on target on average over "
        "steady_patience_window_s, however noisy (an EKF2-like altitude estimate keeps the spread above "
        "steady_window_std_n: the mean is what sets the holding force); default 8, 0 disables")
    steady_patience_window_s: float = Field(3.0, gt=0, description="... over this window [s], default 3")
    steady_patience_mean_n: float = Field(0.15, gt=0, description="... with |mean error| below this [N], default 0.15")
    steady_patience_std_n: float = Field(1.0, gt=0, description="... and a spread below this [N], default 1.0")
    force_filter_tau_s: float = Field(0.05, gt=0, description="low-pass time constant for f_m in the close test [s], default 0.05")
    # load cell health
    stale_timeout_s: float = Field(0.2, gt=0, description="load cell stale after this long without a sample [s], default 0.2")
    # vehicle
    empty_mass_kg: float = Field(1.84, gt=0, description="vehicle mass without payload [kg], default 1.84")
    g0_m_s2: float = Field(STANDARD_GRAVITY_M_S2, gt=0, description="gravity [m/s^2], default 9.80665")
    thrust_min_n: float = Field(0.0, ge=0, description="lowest thrust u_T [N], default 0")
    thrust_max_n: float = Field(36.0, gt=0, description="highest thrust u_T [N], default 36 (6 rotors x 6 N)")
    # grasp check after lift
    grasp_min_weight_n: float = Field(0.3, gt=0, description="weight read after lift that means 'payload held' [N], default 0.3")
    weigh_time_s: float = Field(1.5, gt=0, description="averaging window after lift before the verdict [s], default 1.5 "
                                "(the thrust fit's loaded hover skips the first 0.5 s of it: the climb's braking)")

    @model_validator(mode="after")
    def _check(self) -> ForceControlConfig:
        if self.z_ref_min_m >= self.z_ref_max_m:
            msg = f"ForceControlConfig: z_ref_min_m must be < z_ref_max_m (got {self.z_ref_min_m} >= {self.z_ref_max_m})"
            raise ValueError(msg)
        if self.thrust_min_n >= self.thrust_max_n:
            msg = f"ForceControlConfig: thrust_min_n must be < thrust_max_n (got {self.thrust_min_n} >= {self.thrust_max_n})"
            raise ValueError(msg)
        return self
