"""The simulator's clock policy: real time, a speed factor, or lockstep with the GCS (sans-IO).

Theory of operation
-------------------
The server asks :meth:`SimClock.target_s` "how far may vehicle time run now?" and steps the physics
until it gets there. Three regimes:

* **real time** (default): vehicle time follows the wall clock from an anchor, ``t = t0 + speed *
  (wall - wall0)``; ``speed = 1`` is real time, ``speed > 1`` faster, ``math.inf`` as fast as the
  machine allows. If the machine cannot keep up, the anchor is moved (vehicle time slips; it never
  jumps), and the slip is counted in ``overruns``.
* **lockstep**: a GCS sends ``UG_SIM_LOCKSTEP(time_usec = T)``, a *grant*: vehicle time may advance
  to ``T`` and no further. When the simulation has reached the grant (the last physics step not
  beyond ``T``) and every message for that interval has been sent, the server echoes
  ``UG_SIM_LOCKSTEP`` with ``T`` (:meth:`take_echo`; the present time if ``T`` was in the past). A grant not later than the present
  time is echoed at once. ``time_usec = 0`` releases lockstep: real time resumes from the present
  vehicle time. ``SimClock(lockstep=True)`` starts in lockstep with a grant of 0 (the simulator waits
  for the first grant). A client that never sends a grant (MAVSDK, MAVProxy) gets real time.

Vehicle time never goes backwards; wall time only enters through the ``wall_s`` arguments.
"""

from __future__ import annotations

import math

__all__ = ["SimClock"]


class SimClock:
    """Real time x ``speed`` or lockstep grants (see module docstring).

    Args:
        speed: real-time factor (> 0; ``math.inf`` = unthrottled).
        lockstep: start in lockstep, waiting for the first grant.
        max_lag_s: in real time, how far (vehicle seconds) the simulation may fall behind before
            the anchor is moved instead of catching up in a burst.
    """

    def __init__(self, speed: float = 1.0, lockstep: bool = False, max_lag_s: float = 0.25) -> None:
        if not speed > 0.0:
            msg = f"clock speed factor must be > 0 (got {speed}); use math.inf for as fast as possible"
            raise ValueError(msg)
        self.speed = float(speed)
        self.lockstep = lockstep
        self.max_lag_s = max_lag_s
        self.grant_s = 0.0
        self.grant_us = 0
        self._echoed = True  # nothing to echo before the first grant
        self._anchor: tuple[float, float] | None = None  # (vehicle t0, wall t0)
        self.overruns = 0
        self.grants = 0

    @property
    def unthrottled(self) -> bool:
        return math.isinf(self.speed)

    def target_s(self, sim_t_s: float, wall_s: float) -> float:
        """The vehicle time the simulation may advance to at wall time ``wall_s``."""
        if self.lockstep:
            return self.grant_s
        if self.unthrottled:
            return math.inf
        if self._anchor is None:
            self._anchor = (sim_t_s, wall_s)
        t0, w0 = self._anchor
        target = t0 + self.speed * (wall_s - w0)
        if target - sim_t_s > self.max_lag_s:  # fell behind: slip instead of bursting
            self.overruns += 1
            self._anchor = (sim_t_s, wall_s)
            target = sim_t_s
        return target

    def wall_at(self, t_s: float) -> float | None:
        """Wall time at which vehicle time ``t_s`` is due in real time (None: not time-driven)."""
        if self.lockstep or self.unthrottled or self._anchor is None:
            return None
        t0, w0 = self._anchor
        return w0 + (t_s - t0) / self.speed

    def grant(self, time_usec: int, sim_t_s: float, wall_s: float) -> None:
        """Handle a UG_SIM_LOCKSTEP from the GCS (0 releases lockstep)."""
        if time_usec <= 0:
            self.lockstep = False
            self._echoed = True
            self._anchor = (sim_t_s, wall_s)
            return
        self.lockstep = True
        self.grants += 1
        self.grant_us = max(self.grant_us, int(time_usec))
        self.grant_s = max(self.grant_s, time_usec * 1e-6, sim_t_s)
        self._echoed = False

    def reached(self, sim_t_s: float, dt_s: float) -> bool:
        """True when one more physics step would pass the grant."""
        return sim_t_s + dt_s > self.grant_s + 1e-9

    def take_echo(self, sim_t_s: float, dt_s: float) -> int | None:
        """The time [us] to echo once the grant is reached (once per grant), else None.

        That is the granted time itself (every step up to it is done and nothing happens between
        the last step and the grant), or the present time if the grant lies in the past; so a GCS
        may wait for ``echo >= grant`` even when the grant is not a multiple of the physics step.
        """
        if not self.lockstep or self._echoed or not self.reached(sim_t_s, dt_s):
            return None
        self._echoed = True
        return max(self.grant_us, round(sim_t_s * 1e6))
