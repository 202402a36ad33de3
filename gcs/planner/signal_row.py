"""The planner's row of the signal table (`signals.csv`, columns `gcs.flightlog.signals.COLUMNS`), from values.

One row per planner tick: the observation, the phase and mode, the tick's setpoint (velocity, or
attitude + thrust with the force controller's error), the latest MPC solve while in trajectory mode
and the newest accepted detection. The truth judge adds the payload's true position (simulator only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from aerocommon.types import Vec3
from gcs.force import ForceCommand
from gcs.planner import events as ev
from gcs.planner.observation import Observation

__all__ = ["signal_row"]

_GRIPPER_STATES = {0: "OPEN", 1: "TRANSITION", 2: "CLOSED"}


def signal_row(obs: Observation, commands: Sequence[ev.Command], *, phase: str, zeta: int, c_lock: int,
               mass_est_kg: float | None, mpc_row: Mapping[str, Any], force_cmd: ForceCommand | None,
               nominal_force_n: float, detection_m: Vec3 | None) -> dict[str, Any]:
    """The row of one tick. `mpc_row`: the latest solve's columns (used in trajectory mode only)."""
    p, v = obs.position_m, obs.velocity_m_s
    row: dict[str, Any] = {
        "t_s": obs.t_s, "phase": phase, "zeta": zeta, "c_lock": c_lock,
        "x_m": p[0], "y_m": p[1], "z_m": p[2], "yaw_rad": obs.yaw_rad,
        "vx_m_s": v[0], "vy_m_s": v[1], "vz_m_s": v[2], "yaw_rate_rad_s": obs.yaw_rate_rad_s,
        "f_m_n": obs.force_n, "beta": obs.beta, "gripper_state": _GRIPPER_STATES.get(obs.gripper_state, ""),
        "payload_attached": obs.payload_attached, "mass_est_kg": mass_est_kg,
    }
    for c in commands:
        if isinstance(c, ev.VelocitySetpoint):
            row.update(cmd_vx_m_s=c.velocity_m_s[0], cmd_vy_m_s=c.velocity_m_s[1], cmd_vz_m_s=c.velocity_m_s[2],
                       cmd_yaw_rate_rad_s=c.yaw_rate_rad_s)
            if mpc_row and zeta == 0:
                row.update(mpc_row)  # (its c_lock is the one the solve used)
        elif isinstance(c, ev.AttitudeThrustSetpoint):
            row["u_t_n"] = c.thrust_n
            if force_cmd is not None:
                row.update(e_f_n=force_cmd.e_f_n, f_ref_n=nominal_force_n, ref_z_m=force_cmd.z_ref_m)
    if detection_m is not None:
        row.update(det_x_m=detection_m[0], det_y_m=detection_m[1], det_z_m=detection_m[2])
    return row
