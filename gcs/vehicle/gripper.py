"""Which component is the gripper, and whether it is heard: sans-IO, fed by the state tracker.

The gripper is a MAVLink component of its own on the vehicle's system (docs/mavlink_dialect.md):
found by its HEARTBEAT (``MAV_TYPE_GRIPPER``) or given (``--gripper-component N``). The bundled
simulator's old topology serves UG_GRIPPER_STATUS from the autopilot itself; then the autopilot's
component is the gripper. ``heard`` counts the gripper's messages (HEARTBEAT and status), so a
:class:`~gcs.link.watchdog.LinkWatchdog` on it judges the gripper's silence apart from the autopilot's.
"""

from __future__ import annotations

from mavlink_dialect import jamming_gripper as mav

__all__ = ["GripperWatch"]

_FAULTY = (mav.MAV_STATE_CRITICAL, mav.MAV_STATE_EMERGENCY)


class GripperWatch:
    """The gripper component: discovery, what addresses it, how much of it was heard.

    Args:
        autopilot_component: the autopilot's component id (its own UG_GRIPPER_STATUS counts: old topology).
        component_id: the gripper's component id when given; None: the first MAV_TYPE_GRIPPER HEARTBEAT's.
    """

    def __init__(self, autopilot_component: int, component_id: int | None = None) -> None:
        self.autopilot_component = autopilot_component
        self.component_id = component_id
        self.configured = component_id is not None
        self.heard = 0                 # gripper messages so far (heartbeats and statuses)
        self.heartbeats = 0
        self.statuses = 0
        self.system_status = mav.MAV_STATE_UNINIT
        self.served_by_autopilot = False    # UG_GRIPPER_STATUS came from the autopilot's component

    @property
    def present(self) -> bool:
        """Anything of the gripper was heard."""
        return self.heard > 0

    @property
    def faulty(self) -> bool:
        """The gripper's own HEARTBEAT says it is CRITICAL (dead cell, lost controller, actuator)."""
        return self.system_status in _FAULTY

    @property
    def target_component(self) -> int:
        """The component that gripper commands go to."""
        if self.component_id is not None:
            return self.component_id
        return self.autopilot_component

    def describe(self) -> str:
        """For refusals and logs: who the gripper is (or that none was found)."""
        if self.served_by_autopilot and self.component_id is None:
            return f"gripper (served by the autopilot, component {self.autopilot_component})"
        if self.component_id is None:
            return "gripper (no component with HEARTBEAT type MAV_TYPE_GRIPPER heard)"
        return f"gripper (component {self.component_id})"

    def on_heartbeat(self, component: int, mav_type: int, system_status: int) -> None:
        if mav_type != mav.MAV_TYPE_GRIPPER or component == self.autopilot_component:
            return
        if self.component_id is None:
            self.component_id = component              # discovered by its heartbeat type
        if component == self.component_id:
            self.heartbeats += 1
            self.heard += 1
            self.system_status = system_status

    def accepts_status(self, component: int) -> bool:
        """Count and accept a UG_GRIPPER_STATUS from ``component`` when it is the gripper's."""
        if component == self.autopilot_component and self.component_id is None:
            self.served_by_autopilot = True
        elif component != self.component_id:
            return False
        self.statuses += 1
        self.heard += 1
        return True
