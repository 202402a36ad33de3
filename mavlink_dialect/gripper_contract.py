"""The gripper component's wire contract (docs/mavlink_dialect.md): its id, rates and time-outs.

Both ends read these numbers: the vehicle-side node (``gripper_node``), the bundled simulator's
gripper component and the GCS that watches it. Plain constants, no IO.
"""

from __future__ import annotations

from mavlink_dialect import jamming_gripper as mav

__all__ = [
    "ACTION_TIMEOUT_S", "COMPONENT_ID", "HEARTBEAT_HZ", "HEARTBEAT_LOST_S", "STATUS_HZ", "STATUS_LOST_S",
    "UG_COMMAND_ACK_ID", "PROGRESS_INTERVAL_S", "RESULT_CANCELLED",
]

# MAV_COMP_ID_PERIPHERAL: "generic autopilot peripheral ... devices that do not implement the
# parameter microservice" (common.xml); common.xml has no gripper component id.
COMPONENT_ID = mav.MAV_COMP_ID_PERIPHERAL
HEARTBEAT_HZ = 1.0           # HEARTBEAT MAV_TYPE_GRIPPER / MAV_AUTOPILOT_INVALID
STATUS_HZ = 100.0            # UG_GRIPPER_STATUS
STATUS_LOST_S = 0.5          # no status for this long: the gripper is silent (50 missed messages)
HEARTBEAT_LOST_S = 3.0       # no heartbeat for this long: the component is gone (3 missed, as QGC)
ACTION_TIMEOUT_S = 30.0      # close/open not done by then: FAILED (jamming takes ~4.6 T = 20 s at T = 4.3 s)
PROGRESS_INTERVAL_S = 1.0    # IN_PROGRESS repeated this often while an action runs (as PX4)
UG_COMMAND_ACK_ID = mav.MAVLINK_MSG_ID_UG_GRIPPER_COMMAND  # COMMAND_ACK.command for UG_GRIPPER_COMMAND
# MAV_RESULT_CANCELLED (6) is in common.xml but not in the generated module's enum.
RESULT_CANCELLED = getattr(mav, "MAV_RESULT_CANCELLED", 6)
