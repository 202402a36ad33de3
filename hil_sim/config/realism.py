"""The ``sim.realism`` section: how much the simulator behaves like PX4 on a real vehicle (issue 12).

A preset fills every field's default, explicit fields override it (per field, sub-sections merge):

* ``ideal``: the friend of the GCS (telemetry = truth in the world frame, linear thrust map,
  true MPC_THR_HOVER, unlimited links, the model's exact beta). For unit tests that need the truth.
* ``px4`` (the default): PX4 on an RTK/vision-aided EKF2 vehicle (boot-relative local frame, cm-level estimator
  errors the flight stack flies on, THR_MDL_FAC thrust model with a quadratic rotor and the hover-thrust
  estimator, PX4's mavlink rate limiter, the gripper's own beta estimate).
* ``px4_gps``: ``px4`` with a plain-GPS estimator (metre-level drift).

Numbers cite PX4's parameter defaults (shared/reference/px4-mavlink-facts.md, PX4 parameter
reference) or a typical value named in the field's description.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aerocommon.types import Vec3

__all__ = ["EstimatorRealism", "EstimatorReset", "FramesRealism", "GripperRealism", "LinkRealism",
           "PRESETS", "PilotAction", "PilotRealism", "PropulsionRealism", "RealismConfig"]

_FROZEN = ConfigDict(extra="forbid", frozen=True)


class FramesRealism(BaseModel):
    """Item 1: which frame LOCAL_POSITION_NED and HOME_POSITION are in."""

    model_config = _FROZEN
    boot_relative: bool = Field(
        False, description="local NED relative to the estimator origin = the boot position, as PX4 (px4: true); "
        "false: the simulator's world frame on the wire (ideal)")


class EstimatorReset(BaseModel):
    """A scheduled EKF2 position reset (a fault): the estimate jumps and the reset counter increments."""

    model_config = _FROZEN
    t_s: float = Field(..., ge=0.0, description="vehicle time of the reset [s]; required")
    jump_m: Vec3 = Field(..., description="position jump of the estimate, ENU [m]; required")


class EstimatorRealism(BaseModel):
    """Item 2: EKF2's errors as one position-aided inertial filter's error state (hil_sim.px4.ekf_model)."""

    model_config = _FROZEN
    pos_noise_std_m: float = Field(0.0, ge=0.0, description="aiding sensor's white position noise per axis at 10 Hz [m], filtered by the estimator (px4: 0.02, RTK/vision; gps: 0.3)")
    pos_bias_std_m: float = Field(0.0, ge=0.0, description="stationary std of the aiding sensor's slow position error [m], which the estimate follows (px4: 0.03; gps: 1.5)")
    vel_noise_std_m_s: float = Field(0.0, ge=0.0, description="velocity white noise on the output per axis [m/s] (px4: 0.03)")
    vel_bias_std_m_s: float = Field(0.0, ge=0.0, description="steady velocity error std from the unestimated accelerometer bias [m/s] (px4: 0.01)")
    correction_bandwidth_rad_s: float = Field(
        1.0, gt=0.0, le=20.0, description="natural frequency of the position fusion pulling the errors back [rad/s] "
        "(px4: 1.0, vision/RTK; gps: 0.5)")
    att_noise_std_rad: float = Field(0.0, ge=0.0, description="attitude white noise per axis [rad] (px4: 0.005, 0.3 deg)")
    att_bias_std_rad: float = Field(0.0, ge=0.0, description="stationary std of the attitude bias [rad] (px4: 0.005)")
    bias_tau_s: float = Field(60.0, gt=0.0, description="bias correlation time [s] (px4: 60; gps: 120)")
    delay_s: float = Field(0.0, ge=0.0, le=0.5, description="output lag behind truth [s], a fault (EKF2's output predictor is at IMU time: presets 0)")
    resets: tuple[EstimatorReset, ...] = Field((), description="scheduled position resets (faults); default none")

    @property
    def active(self) -> bool:
        return any((self.pos_noise_std_m, self.pos_bias_std_m, self.vel_noise_std_m_s, self.vel_bias_std_m_s,
                    self.att_noise_std_rad, self.att_bias_std_rad, self.delay_s)) or bool(self.resets)


class PropulsionRealism(BaseModel):
    """Item 3: PX4's thrust model over a rotor whose thrust is not linear in the command."""

    model_config = _FROZEN
    thr_mdl_fac: float = Field(0.0, ge=0.0, le=1.0, description="PX4 THR_MDL_FAC the mixer inverts [-] (PX4 default 0)")
    rotor_curve_factor: float = Field(
        0.0, ge=0.0, le=1.0, description="the vehicle's TRUE curve: thrust/max = (1-k) u + k u^2 for motor command u [-] "
        "(ideal 0: linear; px4 0.35, a typical measured propeller/ESC curve)")
    hover_estimator: bool = Field(False, description="the flight stack follows PX4's hover-thrust estimator "
                                  "(px4: true, MPC_USE_HTE=1; the MPC_THR_HOVER parameter stays); false: the parameter")
    mpc_thr_hover_init: float | None = Field(
        None, gt=0.0, lt=1.0, description="initial hover thrust [-] (PX4 MPC_THR_HOVER, default 0.5 untuned); None: "
        "the tuned airframe's value, the empty vehicle's true hover thrust rounded to 0.05")
    hte_ht_noise: float = Field(0.0036, gt=0.0, description="hover thrust process noise [1/s] (PX4 HTE_HT_NOISE 0.0036)")
    hte_ht_err_init: float = Field(0.1, gt=0.0, description="initial hover thrust std [-] (PX4 HTE_HT_ERR_INIT 0.1)")
    hte_acc_noise_std_m_s2: float = Field(0.5, gt=0.0, description="vertical acceleration measurement std [m/s^2] "
                                          "(PX4 estimates it online; 0.5 typical in hover)")
    hte_acc_gate: float = Field(3.0, gt=0.0, description="innovation gate [std] (PX4 HTE_ACC_GATE 3)")
    hte_vz_thr_m_s: float = Field(2.0, gt=0.0, description="no update above this vertical speed [m/s] (PX4 HTE_VZ_THR 2)")


class LinkRealism(BaseModel):
    """Item 4: the link's data rate (PX4's mavlink rate limiter, ``update_rate_mult``) and the wire's size
    (hil_sim.server.wire: byte budget both ways, serialisation delay, bounded buffer; RADIO_STATUS on radio)."""

    model_config = _FROZEN
    kind: Literal["udp", "usb", "radio", "custom"] = Field(
        "udp", description="udp: unlimited (PX4 SITL -r 4000000, ideal); usb: 921600 baud; radio: 57600 baud (SiK)")
    baud: int | None = Field(None, gt=0, description="serial baud rate [bit/s] for kind custom; default by kind")
    buffer_bytes: int | None = Field(
        None, gt=0, description="bytes buffered in front of the wire per direction, more are dropped [B]; default by "
        "kind: radio 2048 (a SiK radio's serial buffer), usb 65536, custom 2048")

    @property
    def buffer_b(self) -> int | None:
        """The per-direction buffer [bytes], None for unlimited links (udp)."""
        if self.baud_rate is None:
            return None
        return self.buffer_bytes or {"usb": 65536}.get(self.kind, 2048)

    @property
    def baud_rate(self) -> int | None:
        """The link's baud rate [bit/s], None for unlimited."""
        return {"udp": None, "usb": 921_600, "radio": 57_600}.get(self.kind, self.baud)

    @property
    def data_rate_b_s(self) -> float | None:
        """PX4's mavlink data rate [bytes/s]: baud / 20 (half the byte rate) when -r is not given."""
        b = self.baud_rate
        return None if b is None else b / 20.0

    @property
    def capacity_b_s(self) -> float | None:
        """What the wire can carry [bytes/s]: 10 bits per byte (8N1)."""
        b = self.baud_rate
        return None if b is None else b / 10.0

    @model_validator(mode="after")
    def _check(self) -> LinkRealism:
        if self.kind == "custom" and self.baud is None:
            raise ValueError("realism.link: kind 'custom' needs baud (bit/s)")
        return self


class GripperRealism(BaseModel):
    """Item 6: what the gripper's own controller reports instead of the model's truth."""

    model_config = _FROZEN
    estimated_beta: bool = Field(False, description="UG_GRIPPER_STATUS beta from the controller's first-order model "
                                 "of the valve timing (px4: true); false: the model's exact beta")
    tau_error_fraction: float = Field(0.0, gt=-0.9, lt=5.0, description="the controller's time constant = true x (1 + this) "
                                      "[-] (px4: 0.2, a membrane aged against the datasheet)")
    attached_weight_n: float = Field(0.5, gt=0.0, description="payload_attached on the wire: load-cell tension above this "
                                     "after a close [N]; default 0.5 (~50 g)")


class PilotAction(BaseModel):
    """One scripted pilot action: at a vehicle time, or ``after_s`` after an event."""

    model_config = _FROZEN
    t_s: float | None = Field(None, ge=0.0, description="vehicle time [s]; or give on_event")
    on_event: Literal["armed", "airborne", "offboard"] | None = Field(
        None, description="first arming, first time in the air, first entry into OFFBOARD; or give t_s")
    after_s: float = Field(0.0, ge=0.0, description="delay after the event [s]; default 0")
    action: Literal["posctl", "altctl", "rc_loss", "rc_regain", "sticks"] = Field(
        ..., description="take over in POSCTL/ALTCTL, lose or regain the RC link, move the sticks; required")
    sticks: tuple[float, float, float, float] = Field(
        (0.0, 0.0, 0.0, 0.0), description="for 'sticks': forward, right, up, yaw-right deflection in [-1, 1]; "
        "(0, 0, 0, 0) centres them")

    @model_validator(mode="after")
    def _check(self) -> PilotAction:
        if (self.t_s is None) == (self.on_event is None):
            raise ValueError(f"realism.pilot.script: give exactly one of t_s or on_event (got t_s={self.t_s}, "
                             f"on_event={self.on_event})")
        return self


class PilotRealism(BaseModel):
    """Item 5: a safety pilot, MANUAL_CONTROL from a client, PX4's DLL/RC/battery failsafes."""

    model_config = _FROZEN
    enabled: bool = Field(False, description="model manual control and PX4's failsafes (px4: true); false: no pilot, "
                          "offboard loss 0-2 -> Hold (ideal)")
    rc_present: bool = Field(False, description="a safety pilot's RC transmitter is linked at boot (px4: true)")
    script: tuple[PilotAction, ...] = Field((), description="scripted takeovers and RC loss; default none")
    stick_vel_xy_m_s: float = Field(10.0, gt=0.0, description="full stick horizontal speed [m/s] (PX4 MPC_VEL_MANUAL 10)")
    stick_vel_up_m_s: float = Field(3.0, gt=0.0, description="full stick climb [m/s] (PX4 MPC_Z_VEL_MAX_UP 3)")
    stick_vel_down_m_s: float = Field(1.5, gt=0.0, description="full stick descent [m/s] (PX4 MPC_Z_VEL_MAX_DN 1.5)")
    stick_yaw_rate_deg_s: float = Field(150.0, gt=0.0, description="full stick yaw rate [deg/s] (PX4 MPC_MAN_Y_MAX 150)")
    stick_deadzone: float = Field(0.1, ge=0.0, lt=1.0, description="deflection below this holds position (PX4 MPC_HOLD_DZ 0.1)")


class RealismConfig(BaseModel):
    """``sim.realism``: a preset plus per-field overrides (see module docstring)."""

    model_config = _FROZEN
    preset: Literal["ideal", "px4", "px4_gps"] = Field("px4", description="preset filling every default; default px4 (ideal: the simulator's truth on the wire, for unit tests)")
    frames: FramesRealism = Field(default_factory=FramesRealism, description="item 1, frames")
    estimator: EstimatorRealism = Field(default_factory=EstimatorRealism, description="item 2, EKF2 estimate")
    propulsion: PropulsionRealism = Field(default_factory=PropulsionRealism, description="item 3, thrust model + HTE")
    link: LinkRealism = Field(default_factory=LinkRealism, description="item 4, link data rate")
    gripper: GripperRealism = Field(default_factory=GripperRealism, description="item 6, gripper estimate")
    pilot: PilotRealism = Field(default_factory=PilotRealism, description="item 5, pilot and failsafes")
    params: dict[str, float] = Field(
        default_factory=dict, description="the vehicle's parameter file (PX4 names, e.g. {NAV_DLL_ACT: 2}) over "
        "PX4's defaults; AutopilotConfig.params (given by code) still override; default none")

    @model_validator(mode="before")
    @classmethod
    def _fill_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        preset = data.get("preset", "px4")
        base = PRESETS.get(preset)
        if base is None:
            return data  # the Literal check names the bad value
        out: dict[str, Any] = {"preset": preset}
        for section in ("frames", "estimator", "propulsion", "link", "gripper", "pilot"):
            given = data.get(section) or {}
            if isinstance(given, BaseModel):
                given = given.model_dump(exclude_unset=True)
            out[section] = {**base.get(section, {}), **given} if isinstance(given, dict) else given
        if "params" in data:
            out["params"] = data["params"]
        extra = set(data) - set(out) - {"preset"}
        for k in extra:
            out[k] = data[k]  # unknown keys: rejected by extra="forbid" with their name
        return out


_PX4: dict[str, dict[str, object]] = {
    "frames": {"boot_relative": True},
    "estimator": {"pos_noise_std_m": 0.02, "pos_bias_std_m": 0.03, "vel_noise_std_m_s": 0.03,
                  "vel_bias_std_m_s": 0.01, "att_noise_std_rad": 0.005, "att_bias_std_rad": 0.005,
                  "bias_tau_s": 60.0, "correction_bandwidth_rad_s": 1.0},
    "propulsion": {"thr_mdl_fac": 0.0, "rotor_curve_factor": 0.35, "hover_estimator": True},
    "link": {"kind": "udp"},
    "gripper": {"estimated_beta": True, "tau_error_fraction": 0.2},
    "pilot": {"enabled": True, "rc_present": True},
}
PRESETS: dict[str, dict[str, dict[str, object]]] = {  # preset -> section -> field -> value
    "ideal": {},
    "px4": _PX4,
    "px4_gps": {**_PX4, "estimator": {**_PX4["estimator"], "pos_noise_std_m": 0.3, "pos_bias_std_m": 1.5,
                                      "vel_noise_std_m_s": 0.1, "bias_tau_s": 120.0,
                                      "correction_bandwidth_rad_s": 0.5}},
}
