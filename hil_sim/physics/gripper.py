"""Universal jamming gripper (UG) model, paper eqs. (1)-(3): sans-IO, no pybullet.

The coefficients are :class:`~hil_sim.config.gripper.UgParams` (``sim.gripper``).

Theory of operation
-------------------
* ``beta`` (normalised free volume, 1 = open/fluidized, 0 = closed/jammed) follows the first-order
  lag of eq. (2), ``beta(s) = R(s) / (1 + s T)``, towards 0 while CLOSE is commanded and towards 1
  otherwise. ``step`` uses the exact discretisation ``beta <- r + (beta - r) exp(-dt / T)``, so the
  result does not depend on the step size.
* ``state`` classifies beta as in eq. (3) (thresholds configurable; defaults are the paper's 1 %/99 %).
* ``force_n(x_m)``: ``x_m`` is the penetration of the *open, fully extended* membrane's lowest point
  into what is below it (0 at first touch, positive deeper, metres). While jamming, the membrane
  shrinks: its lowest point retracts by ``x_a^u (1 - beta)``, so the penetration of the *current*
  membrane is ``x' = x - x_a^u (1 - beta)`` and eq. (1) is applied to it with the free length
  ``x_a = x_a^u beta`` (eq. (1) in the membrane's own frame):

      F_ug = F_air(h(x'), D) + F_imp(h(x' - x_a)) = F_air(h(x - x_a^u (1 - beta)), D) + F_imp(h(x - x_a^u))

  At a fixed x the force never rises while jamming (the air spring unloads as the membrane shrinks,
  the rigid part engages at a fixed depth), so the vehicle has to descend to keep contact, as the
  paper says, and the stiffness rises from ~0.19 N/mm (air spring) to ~4 N/mm once the descent reaches
  the jammed filler (F_imp). See docs/deviations.md for why this and not the authors' models.
* ``GraspLogic`` decides attachment: attach when the membrane reaches CLOSED while CLOSE is
  commanded and contact was kept through the whole transition with enough activation force; the
  holding force grows with the mean activation force seen while jamming (TRIGGER: 15 N at 2.5 N);
  contact lost during the transition fails the grasp; OPEN releases; a pull beyond the holding
  force drops the payload.

Sign convention: force is compression positive (the load cell reads a hanging payload negative).
"""

from __future__ import annotations

import math
from enum import IntEnum

from hil_sim.config.gripper import UgParams  # the coefficients live in config/; re-exported here

__all__ = ["GraspLogic", "GripperState", "UgGripper", "UgParams", "classify_beta"]


class GripperState(IntEnum):
    """Membrane state per eq. (3); values equal the dialect's UG_GRIPPER_STATE."""

    OPEN = 0
    TRANSITION = 1
    CLOSED = 2


def classify_beta(beta: float, params: UgParams) -> GripperState:
    """Eq. (3): CLOSED if beta <= closed threshold, OPEN if >= open threshold, else TRANSITION."""
    if beta <= params.closed_threshold:
        return GripperState.CLOSED
    if beta >= params.open_threshold:
        return GripperState.OPEN
    return GripperState.TRANSITION


def _h(y: float) -> float:
    """Compression-only action of the springs, eq. (1)."""
    return max(0.0, y)


class UgGripper:
    """The UG plant: beta dynamics (2), state (3) and contact force (1) with membrane shrinkage."""

    def __init__(self, params: UgParams | None = None) -> None:
        self.params = params if params is not None else UgParams()
        self._beta = self.params.initial_beta
        self._close = self._beta < 0.5

    # -- commands and time -------------------------------------------------------------------
    def command(self, close: bool) -> None:
        """CLOSE (jam, beta -> 0) when ``close`` is true, else OPEN (fluidize, beta -> 1)."""
        self._close = bool(close)

    @property
    def close_commanded(self) -> bool:
        return self._close

    def step(self, dt_s: float) -> None:
        """Advance beta by ``dt_s`` seconds (exact solution of the first-order lag (2))."""
        if not (dt_s >= 0.0 and math.isfinite(dt_s)):
            msg = f"UgGripper.step: dt_s must be finite and >= 0 (got {dt_s!r})"
            raise ValueError(msg)
        target = 0.0 if self._close else 1.0
        self._beta = target + (self._beta - target) * math.exp(-dt_s / self.params.time_constant_s)

    # -- state ---------------------------------------------------------------------------------
    @property
    def beta(self) -> float:
        """Normalised free volume, 1 open .. 0 jammed."""
        return self._beta

    @property
    def state(self) -> GripperState:
        return classify_beta(self._beta, self.params)

    @property
    def free_length_m(self) -> float:
        """Paper's free length x_a = x_a^u * beta [m]."""
        return self.params.x_a_u_m * self._beta

    @property
    def retraction_m(self) -> float:
        """How far the membrane's lowest point has retracted from its open position [m] (0 for 'eq1')."""
        if self.params.force_law == "eq1":
            return 0.0
        return self.params.x_a_u_m * (1.0 - self._beta)

    @property
    def extension_m(self) -> float:
        """Lowest membrane point below the housing's hard stop [m]: travel when open, less when jammed."""
        return self.params.travel_m - self.retraction_m

    # -- force law -----------------------------------------------------------------------------
    def f_air_n(self, x_m: float) -> float:
        """Air-spring force F_air(h(x), D) of the fit, x in m, D in mm (as identified) [N]."""
        p = self.params
        return float(p.a1 * (p.payload_diameter_m * 1000.0) * _h(x_m) ** p.a2)  # float ** float is Any to mypy

    def f_imp_n(self, x_m: float) -> float:
        """Lumped filler/structure force F_imp(h(x)) [N]."""
        p = self.params
        return float(p.a3 * _h(x_m) ** p.a4)

    def force_n(self, x_m: float) -> float:
        """Contact force [N] at penetration ``x_m`` of the open membrane's lowest point (eq. (1)).

        Accounts for the shrinkage with beta; 0 for x_m <= retraction (no contact).
        """
        if not math.isfinite(x_m):
            msg = f"UgGripper.force_n: x_m must be finite (got {x_m!r})"
            raise ValueError(msg)
        law = self.params.force_law
        if law == "eq1":                             # (1) literally: no shrinkage, F_imp engages as x_a falls
            return self.f_air_n(x_m) + self.f_imp_n(x_m - self.free_length_m)
        x_cur = x_m - self.retraction_m              # penetration of the current membrane
        if law == "blend":
            return self._beta * self.f_air_n(x_cur) + (1.0 - self._beta) * self.f_imp_n(x_cur)
        return self.f_air_n(x_cur) + self.f_imp_n(x_cur - self.free_length_m)

    def stiffness_n_m(self, x_m: float) -> float:
        """dF/dx at ``x_m`` for the present beta [N/m] (analytic)."""
        p = self.params
        w_air, w_imp = 1.0, 1.0
        if p.force_law == "eq1":
            x_cur, x_imp = x_m, x_m - self.free_length_m
        elif p.force_law == "blend":
            x_cur = x_imp = x_m - self.retraction_m
            w_air, w_imp = self._beta, 1.0 - self._beta
        else:
            x_cur = x_m - self.retraction_m
            x_imp = x_cur - self.free_length_m
        k = 0.0
        if x_cur > 0.0:
            k += w_air * p.a1 * p.payload_diameter_m * 1000.0 * p.a2 * x_cur ** (p.a2 - 1.0)
        if x_imp > 0.0:
            k += w_imp * p.a3 * p.a4 * x_imp ** (p.a4 - 1.0)
        return k

    def in_contact(self, x_m: float) -> bool:
        """True when the current (possibly shrunken) membrane touches what is below."""
        return x_m > self.retraction_m


class GraspLogic:
    """Attach/hold/drop decisions from the jamming history (sans-IO; the simulator drives it).

    ``update`` is called every physics or sensor step with the contact flag, the contact force
    (compression positive; a hanging payload pulls, i.e. reads negative) and the gripper state.
    """

    def __init__(self, params: UgParams | None = None) -> None:
        self.params = params if params is not None else UgParams()
        self.attached = False
        self.holding_force_n = 0.0
        self.failed_reason: str | None = None     # why the present closing attempt cannot grasp
        self.last_event: str | None = None        # "attached", "released", "dropped: ..." (for logs)
        self._jamming = False
        self._sum_f = 0.0
        self._n_f = 0
        self._last_contact_t_s: float | None = None

    @property
    def mean_activation_force_n(self) -> float:
        return self._sum_f / self._n_f if self._n_f else 0.0

    def holding_force_for(self, activation_force_n: float) -> float:
        """Holding-force law: linear in the activation force (15 N at 2.5 N), capped [N]."""
        p = self.params
        if activation_force_n < p.min_activation_force_n:
            return 0.0
        return min(p.hold_per_activation * activation_force_n, p.holding_force_max_n)

    def update(self, t_s: float, in_contact: bool, force_n: float, state: GripperState,
               close_commanded: bool = True) -> bool:
        """Advance the grasp logic; returns whether a payload is attached after this step.

        Args:
            t_s: time [s], used to debounce contact flicker (``contact_debounce_s``).
            in_contact: membrane touches the payload.
            force_n: contact/load-cell force [N], compression positive.
            state: membrane state per eq. (3).
            close_commanded: CLOSE is the present command (False = OPEN commanded).
        """
        if in_contact:
            self._last_contact_t_s = t_s
        elif (self._last_contact_t_s is not None
              and t_s - self._last_contact_t_s <= self.params.contact_debounce_s):
            in_contact = True                    # debounce: a one-step flicker is not a lost contact
        if not close_commanded:
            if self.attached:
                self.attached = False
                self.holding_force_n = 0.0
                self.last_event = "released"
            if state == GripperState.OPEN:       # a new attempt may start from a fluidized membrane
                self._reset_attempt()
            return self.attached

        if self.attached:
            if -force_n > self.holding_force_n:
                self.attached = False
                self.last_event = f"dropped: pull {-force_n:.2f} N > holding force {self.holding_force_n:.2f} N"
                self.holding_force_n = 0.0
                self.failed_reason = "dropped"
            return self.attached

        if self.failed_reason is not None:
            return False
        if state == GripperState.OPEN and not self._jamming:
            # CLOSE commanded, beta has not left OPEN yet: jamming starts at the first step away.
            if in_contact:
                self._accumulate(force_n)
            return False
        self._jamming = True
        if not in_contact:
            self.failed_reason = "contact lost during the jamming transition"
            self.last_event = "failed: " + self.failed_reason
            return False
        self._accumulate(force_n)
        if state == GripperState.CLOSED:
            hold = self.holding_force_for(self.mean_activation_force_n)
            if hold <= 0.0:
                self.failed_reason = (f"mean activation force {self.mean_activation_force_n:.2f} N below "
                                      f"{self.params.min_activation_force_n:.2f} N")
                self.last_event = "failed: " + self.failed_reason
                return False
            self.attached = True
            self.holding_force_n = hold
            self.last_event = "attached"
        return self.attached

    def _accumulate(self, force_n: float) -> None:
        if math.isfinite(force_n):
            self._sum_f += max(force_n, 0.0)
            self._n_f += 1

    def _reset_attempt(self) -> None:
        self._jamming = False
        self.failed_reason = None
        self._sum_f = 0.0
        self._n_f = 0
