"""Filtered payload position, outlier gate, c_lock with hysteresis and confirmation.

Theory of operation:
- The payload is static up to a slow random walk (prop wash may push it), so the filter is a
  3-D Kalman filter with an identity model: predict P += q^2 dt I; update with a measurement
  whose std grows with range (sigma = meas_std_m + meas_std_per_m * range).
- The filter starts at the mission's rough payload position with std `prior_std_m` (paper:
  known to +-0.5 m), or at the first detection when there is no prior.
- Gate: a detection is accepted when its Mahalanobis distance to the estimate, with the
  innovation covariance S = P + R, is at most `gate_sigma`. Early on P is the prior's, so the
  gate is wide; once converged it is a few centimetres.
- Re-acquire: `reacquire_count` rejected detections in a row that agree with each other within
  `reacquire_spread_m` mean the estimate is wrong (say, the prior was far off, or the payload
  was knocked over); the filter restarts on them.
- c_lock (eq. 18's switch): 0 -> 1 after `lock_on_count` accepted detections in a row;
  1 -> 0 when no detection was accepted for `lost_timeout_s` (time passes through `update` and
  `handle_timer`). A single outlier does not drop the lock; a short occlusion does not either.
- Confirmed: after `confirm_count` accepted detections with the estimate's std below
  `confirm_std_m`; from then on the mission uses `estimate_enu_m` instead of its rough prior.
  It stays confirmed while locked or not (the payload does not move on its own) until a
  re-acquire restarts the filter.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gcs.perception.config import TrackerConfig

__all__ = ["PayloadTracker"]

Vec = NDArray[np.float64]


class PayloadTracker:
    """Sans-IO payload tracker driven by vehicle time.

    Args:
        cfg: tracker settings.
        prior_enu_m: the mission's rough payload position, or None to start on the first detection.
    """

    def __init__(self, cfg: TrackerConfig, prior_enu_m: ArrayLike | None = None) -> None:
        self._cfg = cfg
        self._x: Vec | None = None if prior_enu_m is None else np.asarray(prior_enu_m, dtype=float).copy()
        self._p = np.eye(3) * cfg.prior_std_m**2
        self._t_s: float | None = None
        self._last_accept_t_s: float | None = None
        self._streak = 0
        self._n_accepted = 0
        self._c_lock = 0
        self._confirmed = False
        self._rejected: deque[Vec] = deque(maxlen=cfg.reacquire_count)

    # -- outputs -------------------------------------------------------------------------------
    @property
    def estimate_enu_m(self) -> Vec | None:
        """Current payload position estimate in world ENU [m] (the prior until detections)."""
        return None if self._x is None else self._x.copy()

    @property
    def std_m(self) -> float:
        """RMS std of the estimate over the three axes [m]."""
        return math.sqrt(float(np.trace(self._p)) / 3.0)

    @property
    def c_lock(self) -> int:
        """1 while the payload is tracked, 0 once lost (eq. 18)."""
        return self._c_lock

    @property
    def confirmed(self) -> bool:
        """True once the camera's estimate should replace the mission's rough payload position."""
        return self._confirmed

    @property
    def last_accept_t_s(self) -> float | None:
        """Vehicle time of the last accepted detection [s]."""
        return self._last_accept_t_s

    @property
    def accepted_count(self) -> int:
        """Detections accepted since the filter (re)started."""
        return self._n_accepted

    # -- time ----------------------------------------------------------------------------------
    def get_timer(self) -> float | None:
        """Vehicle time at which c_lock drops if nothing is accepted before, or None."""
        if self._c_lock and self._last_accept_t_s is not None:
            return self._last_accept_t_s + self._cfg.lost_timeout_s
        return None

    def handle_timer(self, t_s: float) -> None:
        """Let time pass to t_s (drops c_lock after the lost time-out)."""
        last = self._last_accept_t_s
        if last is not None and t_s - last >= self._cfg.lost_timeout_s:
            self._c_lock = 0
            self._streak = 0

    def _predict(self, t_s: float) -> None:
        if self._t_s is not None and t_s > self._t_s:
            self._p += np.eye(3) * self._cfg.process_std_m_s**2 * (t_s - self._t_s)
        self._t_s = t_s if self._t_s is None else max(self._t_s, t_s)

    # -- measurements --------------------------------------------------------------------------
    def meas_std_m(self, range_m: float) -> float:
        """Std [m] of one detection at the given camera range."""
        return self._cfg.meas_std_m + self._cfg.meas_std_per_m * range_m

    def update(self, t_s: float, p_world_m: ArrayLike, range_m: float) -> bool:
        """Offer one detection (world ENU [m]) seen at camera range range_m; True if accepted."""
        self.handle_timer(t_s)
        self._predict(t_s)
        z = np.asarray(p_world_m, dtype=float)
        r = np.eye(3) * self.meas_std_m(range_m) ** 2
        if self._x is None:
            self._restart(z, r)
            return self._accept(t_s)
        s = self._p + r
        innov = z - self._x
        d2 = float(innov @ np.linalg.solve(s, innov))
        if d2 <= self._cfg.gate_sigma**2:
            gain = self._p @ np.linalg.inv(s)
            self._x = self._x + gain @ innov
            self._p = (np.eye(3) - gain) @ self._p
            self._rejected.clear()
            return self._accept(t_s)
        self._rejected.append(z)
        if not self._c_lock:
            self._streak = 0
        if len(self._rejected) == self._cfg.reacquire_count:
            pts = np.array(self._rejected)
            if float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1))) <= self._cfg.reacquire_spread_m:
                self._restart(pts.mean(axis=0), r / len(pts))
                self._n_accepted = len(pts) - 1
                return self._accept(t_s)
        return False

    def _restart(self, x: Vec, p: Vec) -> None:
        self._x = x.copy()
        self._p = p.copy()
        self._n_accepted = 0
        self._confirmed = False
        self._rejected.clear()

    def _accept(self, t_s: float) -> bool:
        self._last_accept_t_s = t_s
        self._n_accepted += 1
        self._streak += 1
        if self._streak >= self._cfg.lock_on_count:
            self._c_lock = 1
        if self._n_accepted >= self._cfg.confirm_count and self.std_m <= self._cfg.confirm_std_m:
            self._confirmed = True
        return True
