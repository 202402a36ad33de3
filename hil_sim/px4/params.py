"""The parameters the simulated autopilot honours: PX4's names, types, defaults and ranges.

``hil_sim.px4.param_protocol`` serves them over the parameter protocol (PARAM_REQUEST_READ/LIST,
PARAM_SET) and the commander reads them; defaults are PX4's (shared/reference/px4-mavlink-facts.md) unless the doc
string says otherwise; the flight stack's (MPC_THR_HOVER, the MPC_* limits, THR_MDL_FAC) are replaced at
boot by the simulated vehicle's parameter file (its ``sim.flight_stack`` and ``sim.realism.propulsion``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PARAM_SPECS", "READ_ONLY", "SPEC_BY_NAME", "ParamSpec"]


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """A parameter the simulator honours: PX4 name, type ('f' REAL32, 'i' INT32), default, range."""

    name: str
    kind: str
    default: float
    minimum: float
    maximum: float
    doc: str


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("COM_OF_LOSS_T", "f", 1.0, 0.0, 60.0, "offboard signal timeout [s]"),
    ParamSpec("COM_OBL_RC_ACT", "i", 0, 0, 7, "offboard loss action: 0-2 hold (no RC), 3 RTL, 4 land, 5 hold, 6/7 disarm"),
    ParamSpec("COM_DISARM_LAND", "f", 2.0, -1.0, 20.0, "auto-disarm delay after landing [s]; <= 0 off"),
    ParamSpec("COM_DISARM_PRFLT", "f", 10.0, -1.0, 20.0, "auto-disarm if no takeoff after arming [s]; <= 0 off"),
    ParamSpec("MIS_TAKEOFF_ALT", "f", 2.5, 0.0, 80.0, "takeoff altitude above home [m]"),
    ParamSpec("MPC_LAND_SPEED", "f", 0.7, 0.2, 3.0, "landing descent speed [m/s]"),
    ParamSpec("MPC_THR_HOVER", "f", 0.5, 0.1, 0.8, "hover thrust for attitude+thrust setpoints [-]"),
    ParamSpec("THR_MDL_FAC", "f", 0.0, 0.0, 1.0, "thrust model factor the mixer inverts (0 linear, 1 quadratic) [-]"),
    ParamSpec("MPC_THR_MAX", "f", 1.0, 0.0, 1.0, "max collective thrust in position control [-]"),
    ParamSpec("MPC_THR_MIN", "f", 0.12, 0.05, 1.0, "min collective thrust in position control [-]"),
    ParamSpec("MPC_XY_VEL_MAX", "f", 12.0, 0.0, 20.0, "horizontal velocity limit [m/s]"),
    ParamSpec("MPC_Z_VEL_MAX_UP", "f", 3.0, 0.5, 8.0, "ascent velocity limit [m/s]"),
    ParamSpec("MPC_Z_VEL_MAX_DN", "f", 1.5, 0.5, 4.0, "descent velocity limit [m/s]"),
    ParamSpec("MPC_TILTMAX_AIR", "f", 45.0, 20.0, 89.0, "tilt limit in the air [deg]"),
    ParamSpec("MPC_TKO_SPEED", "f", 1.5, 1.0, 5.0, "takeoff climb speed [m/s]"),
    ParamSpec("RTL_RETURN_ALT", "f", 5.0, 0.0, 150.0, "return altitude above home [m]"),
    ParamSpec("PD_GRIPPER_EN", "i", 1, 0, 1, "gripper enabled (DO_GRIPPER answered)"),
    ParamSpec("PD_GRIPPER_TO", "f", 3.0, 0.0, 60.0, "gripper action time-out: ACCEPTED after this [s]"),
    ParamSpec("COM_DL_LOSS_T", "f", 10.0, 5.0, 300.0, "data link (GCS heartbeat) loss timeout [s]"),
    ParamSpec("NAV_DLL_ACT", "i", 0, 0, 6, "data link loss action: 0 off, 1 hold, 2 return, 3 land, 5/6 disarm"),
    ParamSpec("COM_RC_LOSS_T", "f", 0.5, 0.0, 35.0, "manual control (RC/joystick) loss timeout [s]"),
    ParamSpec("NAV_RCL_ACT", "i", 2, 1, 6, "RC loss action: 1 hold, 2 return, 3 land, 5/6 disarm"),
    ParamSpec("COM_RCL_EXCEPT", "i", 0, 0, 7, "modes exempt from RC loss: bit0 mission, bit1 hold, bit2 offboard"),
    ParamSpec("COM_FAIL_ACT_T", "f", 5.0, 0.0, 25.0, "hold this long before a failsafe action [s]"),
    ParamSpec("BAT_LOW_THR", "f", 0.15, 0.12, 0.5, "low battery warning threshold [-]"),
    ParamSpec("BAT_CRIT_THR", "f", 0.07, 0.05, 0.25, "critical battery threshold [-]"),
    ParamSpec("BAT_EMERGEN_THR", "f", 0.05, 0.03, 0.1, "emergency battery threshold [-]"),
    ParamSpec("COM_LOW_BAT_ACT", "i", 0, 0, 3, "battery failsafe: 0 warn, 2 land, 3 return then land"),
    ParamSpec("MAV_SYS_ID", "i", 1, 1, 250, "system id (read-only here)"),
    ParamSpec("MAV_TYPE", "i", 13, 0, 50, "MAV_TYPE (13 = hexarotor; read-only here)"),
)
SPEC_BY_NAME = {s.name: s for s in PARAM_SPECS}
READ_ONLY = {"MAV_SYS_ID", "MAV_TYPE"}
