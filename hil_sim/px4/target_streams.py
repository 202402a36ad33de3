"""PX4's onboard setpoint and estimator streams (issue 24): ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED,
ESTIMATOR_STATUS, built from the flight stack's last tick and the estimator model.

* ATTITUDE_TARGET: the attitude and body-rate setpoints of the last control tick (NED/FRD) and
  ``thrust`` = the flight stack's commanded collective thrust, normalised (what PX4 puts there:
  ``-vehicle_attitude_setpoint.thrust_body[2]``, before THR_MDL_FAC and the rotor).
* POSITION_TARGET_LOCAL_NED: the active trajectory setpoint in the local frame (the estimator
  origin), the velocity setpoint the position loop made of it; components PX4 does not control are
  flagged in ``type_mask`` as it does for NaN fields.
* ESTIMATOR_STATUS: the solution flags of a healthy EKF2, the position innovation test ratio
  (innovation / (gate 5 x sensor std)) and the reported accuracies.
"""

from __future__ import annotations

import math

from hil_sim.px4.ekf_model import EstimatorModel
from hil_sim.px4.flight_stack import FlightStack, TrajectorySetpoint
from hil_sim.px4.snapshot import q_enu_flu_to_ned_frd_fast
from mavlink_dialect import jamming_gripper as mav

__all__ = ["attitude_target", "estimator_status", "position_target_local_ned"]

_Q_RATES_IGNORE = 0  # rates and attitude are both given
_GATE = 5.0  # EKF2_GPS_P_GATE / EKF2_EV_POS_GATE default [std]
_EKF_OK = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_VELOCITY_VERT
           | mav.ESTIMATOR_POS_HORIZ_REL | mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_POS_VERT_ABS
           | mav.ESTIMATOR_PRED_POS_HORIZ_REL | mav.ESTIMATOR_PRED_POS_HORIZ_ABS)


def attitude_target(enc: mav.MAVLink, t_ms: int, fl: FlightStack) -> mav.MAVLink_attitude_target_message:
    q = q_enu_flu_to_ned_frd_fast(fl.attitude_sp_wxyz)
    p, qr, r = fl.rate_sp_rad_s
    return enc.attitude_target_encode(t_ms, _Q_RATES_IGNORE, q, p, -qr, -r, float(fl.thrust_norm))


def position_target_local_ned(enc: mav.MAVLink, t_ms: int, fl: FlightStack,
                              origin_m: tuple[float, float, float]) -> mav.MAVLink_position_target_local_ned_message:
    sp = fl.setpoint
    nan = float("nan")
    pos = sp.position_m if isinstance(sp, TrajectorySetpoint) else (nan, nan, nan)
    yaw_enu = sp.yaw_rad if isinstance(sp, TrajectorySetpoint) else nan
    yaw_rate = sp.yaw_rate_rad_s if isinstance(sp, TrajectorySetpoint) else nan
    e, n, u = (pos[0] - origin_m[0], pos[1] - origin_m[1], pos[2] - origin_m[2])
    ve, vn, vu = fl.velocity_sp_m_s
    mask = mav.POSITION_TARGET_TYPEMASK_AX_IGNORE | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE \
        | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    bits = (mav.POSITION_TARGET_TYPEMASK_X_IGNORE, mav.POSITION_TARGET_TYPEMASK_Y_IGNORE,
            mav.POSITION_TARGET_TYPEMASK_Z_IGNORE)
    for bit, v in zip(bits, (n, e, u), strict=True):
        if not math.isfinite(v):
            mask |= bit
    if not math.isfinite(yaw_enu):
        mask |= mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    if not math.isfinite(yaw_rate):
        mask |= mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    yaw_ned = math.pi / 2.0 - yaw_enu if math.isfinite(yaw_enu) else nan
    return enc.position_target_local_ned_encode(t_ms, mav.MAV_FRAME_LOCAL_NED, mask, n, e, -u, vn, ve, -vu,
                                                nan, nan, nan, yaw_ned, -yaw_rate if math.isfinite(yaw_rate) else nan)


def estimator_status(enc: mav.MAVLink, t_us: int, est: EstimatorModel | None) -> mav.MAVLink_estimator_status_message:
    if est is None:  # ideal: a perfect estimator
        return enc.estimator_status_encode(t_us, _EKF_OK, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    c = est.cfg
    sensor = max(1e-3, math.hypot(c.pos_noise_std_m, c.pos_bias_std_m))
    ix, iy, iz = est.innovation_m
    h_ratio = math.hypot(ix, iy) / (_GATE * sensor)
    v_ratio = abs(iz) / (_GATE * sensor)
    h_acc, v_acc = est.position_std_m
    flags = _EKF_OK if max(h_ratio, v_ratio) < 1.0 else mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ
    return enc.estimator_status_encode(t_us, flags, 0.0, h_ratio, v_ratio, 0.0, 0.0, 0.0, h_acc, v_acc)
