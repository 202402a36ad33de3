"""TIMESYNC as PX4 answers it, and the simulated companion computer's clock.

PX4's MavlinkTimesync answers a request TIMESYNC(tc1=0, ts1) with TIMESYNC(tc1=its own time [ns],
ts1 echoed), so the requester can estimate the offset between the two clocks. `timesync_answer`
does the same on the simulator's vehicle time.

`CompanionClock` is the clock of the simulated companion computer that carries the camera: the
simulator stamps camera frames with it (as a RealSense stamps frames with the host's clock), and the
embedded GCS reads it as its own clock. `offset_s` and `drift_ppm` (the mission's
`sim.companion_clock`) make it deliberately disagree with vehicle time, so a test can show that the
GCS's TIMESYNC estimate puts frames back on vehicle time. Both zero (the default): the companion
clock is vehicle time.
"""

from __future__ import annotations

from hil_sim.config.sim import CompanionClockConfig  # the settings live in config/; re-exported here
from mavlink_dialect import jamming_gripper as mav

__all__ = ["CompanionClock", "CompanionClockConfig", "timesync_answer"]


class CompanionClock:
    """companion = vehicle * (1 + drift) + offset."""

    def __init__(self, config: CompanionClockConfig | None = None) -> None:
        self.config = config or CompanionClockConfig()
        self._rate = 1.0 + self.config.drift_ppm * 1e-6

    def ns(self, vehicle_t_s: float) -> int:
        """Companion time [ns] at a vehicle time [s]."""
        return round((vehicle_t_s * self._rate + self.config.offset_s) * 1e9)

    def us(self, vehicle_t_s: float) -> int:
        """Companion time [us] at a vehicle time [s] (camera frame stamps)."""
        return round((vehicle_t_s * self._rate + self.config.offset_s) * 1e6)


def timesync_answer(
    encoder: mav.MAVLink, t_s: float, msg: mav.MAVLink_timesync_message
) -> mav.MAVLink_timesync_message | None:
    """PX4's answer to a TIMESYNC at vehicle time t_s: tc1 = our time [ns], ts1 echoed; None for
    an answer (tc1 != 0), which PX4 uses for its own estimate and does not reply to."""
    if int(msg.tc1) != 0:
        return None
    return encoder.timesync_encode(int(t_s * 1e9), int(msg.ts1))
