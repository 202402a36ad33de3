"""Force control for grasping with the jamming gripper (paper "Force control", eqs. (32)-(41), Table 2).

Public API (sans-IO; vehicle time in seconds; ENU altitude, z up; SI units):

    from gcs.force import ForceController, ForceControlConfig, ThrustMapConfig

    ctl = ForceController(ForceControlConfig(), ThrustMapConfig(empty_mass_kg=1.84, hover_thrust=0.5))
    ctl.reset(t_s)                                     # entering force mode (APPROACH)
    cmd = ctl.step(t_s, f_m_n, z_m, vz_m_s,            # every UG_GRIPPER_STATUS (100 Hz)
                   beta=status.beta, gripper_state=status.state, f_m_t_s=status.time_usec * 1e-6)
    # cmd.thrust_n [N], cmd.thrust_norm -> SET_ATTITUDE_TARGET (level, held yaw)
    # cmd.close_gripper -> send UG_GRIPPER_COMMAND CLOSE once it turns True
    # cmd.closed -> the gripper reported CLOSED after our CLOSE: lift may start
    # cmd.phase: APPROACH, TRACKING, JAMMING, JAMMED, FAULT; cmd.fault: why force mode stopped
    #   (NaN / stale load cell > stale_timeout_s: holds altitude, never closes; leave via reset)
    cmd = ctl.hold(t_s, z_ref_m, z_m, vz_m_s)          # off-contact altitude hold, mass feed-forward

    weigher = PayloadWeigher(cfg.grasp_min_weight_n, cfg.weigh_time_s); weigher.start(t_lift_s)
    res = weigher.update(t_s, f_m_n)                   # -> WeighResult(verdict HELD/NOT_HELD/PENDING, mass)
    ctl.mass.set_payload(res.payload_mass_kg)          # feed-forward (after release: ctl.mass.clear())
    ThrustMapping(ThrustMapConfig(...)).normalise(u_T_n) -> NormalisedThrust(thrust, saturated)

Building blocks: SlidingModeAltitude (35)-(40) with sat (38) or sign (37); ForceTracker (41) with
anti-windup; ContactDetector (Remark 2), ForceFilter, LoadCellMonitor; SteadyStateDetector (c_e1, c_e2)
and WindowedSteadyDetector (gusts); StiffnessEstimator; LoadCellTare (hover tare, baseline, noise-aware
contact threshold, plausibility). Gravity is `aerocommon.constants.STANDARD_GRAVITY_M_S2` unless configured.
"""

from gcs.force.config import ForceControlConfig, ThrustMapConfig
from gcs.force.contact import ContactDetector, ForceFilter, LoadCellMonitor
from gcs.force.controller import ForceCommand, ForceController, ForcePhase
from gcs.force.grasp import GraspVerdict, PayloadWeigher, SteadyStateDetector, WeighResult, WindowedSteadyDetector
from gcs.force.smc import SlidingModeAltitude, SmcOutput, sat, sign
from gcs.force.tare import LoadCellTare, TareStep
from gcs.force.thrust import MassFeedForward, NormalisedThrust, ThrustMapping
from gcs.force.tracker import ForceTracker, StiffnessEstimator

__all__ = [
    "ContactDetector",
    "ForceCommand",
    "ForceControlConfig",
    "ForceController",
    "ForceFilter",
    "ForcePhase",
    "ForceTracker",
    "GraspVerdict",
    "LoadCellMonitor",
    "LoadCellTare",
    "MassFeedForward",
    "NormalisedThrust",
    "PayloadWeigher",
    "SlidingModeAltitude",
    "SmcOutput",
    "SteadyStateDetector",
    "StiffnessEstimator",
    "TareStep",
    "ThrustMapConfig",
    "ThrustMapping",
    "WeighResult",
    "WindowedSteadyDetector",
    "sat",
    "sign",
]
