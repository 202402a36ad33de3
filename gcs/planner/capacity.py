"""Can the airframe carry what it weighed? The thrust side from the vehicle, measured in flight (issue 25).

`make_probe` builds the `gcs.force.thrust_probe.ThrustProbe` at preflight from what the autopilot says
(THR_MDL_FAC, MPC_THR_MAX; a parameter it does not have is noted, with the default used) and the
mission's `vehicle` (`max_thrust_n` from a thrust stand, `rotor_curve_factor`). The look hover feeds
the GCS's own thrust command (`note_empty_hover`), the weigh hover the autopilot's (ATTITUDE_TARGET,
`note_loaded_hover`). `capacity_problem` is the verdict after the weigh step: from the fit's lower
bound when both hovers were measured, else from the hover-thrust parameter, saying which.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from gcs.autopilot import AutopilotProfile, ParamKey
from gcs.force.thrust_model import ThrustCurve
from gcs.force.thrust_probe import ThrustProbe

if TYPE_CHECKING:
    from gcs.mission.schema import Mission
    from gcs.planner.context import Controllers, GraspContext
    from gcs.planner.observation import Observation
    from gcs.planner.stats import RunStats

__all__ = ["capacity_problem", "make_probe", "note_empty_hover", "note_loaded_hover", "thrust_summary"]

log = logging.getLogger(__name__)

_G0 = 9.80665
_CMD_MAX = 0.95  # the highest normalised thrust the GCS sends (ThrustMapConfig.max_thrust)
# the load cell's mass uncertainty after the tare: 2 % of the reading plus 5 g (bias and drift over ~20 s)
_LOAD_CELL_REL, _LOAD_CELL_ABS_KG = 0.02, 0.005


def _param(profile: AutopilotProfile, params: Mapping[str, float], key: ParamKey) -> tuple[str, float | None]:
    try:
        name = profile.param_name(key)
    except KeyError:
        return key.value, None
    return name, params.get(name)


def make_probe(m: Mission, profile: AutopilotProfile, params: Mapping[str, float]) -> tuple[ThrustProbe, list[str]]:
    """The probe and the notes on what the vehicle did not say (the defaults used instead)."""
    notes = []
    fac_name, fac = _param(profile, params, ParamKey.THRUST_MODEL_FACTOR)
    if fac is None or not 0.0 <= fac <= 1.0:
        notes.append(f"{fac_name} not readable (got {fac}): thrust taken as linear in the command")
        fac = 0.0
    max_name, thr_max = _param(profile, params, ParamKey.THRUST_MAX)
    if thr_max is None or not 0.0 < thr_max <= 1.0:
        notes.append(f"{max_name} not readable (got {thr_max}): highest command {_CMD_MAX:g}")
        thr_max = 1.0
    v = m.vehicle
    curve = ThrustCurve(float(fac), v.rotor_curve_factor)
    probe = ThrustProbe(curve, v.mass_kg, min(_CMD_MAX, float(thr_max)), m.control.thrust_margin, v.max_thrust_n)
    return probe, notes


def note_empty_hover(c: Controllers, stats: RunStats, thrust_normalized: float, vz_m_s: float, t_s: float) -> None:
    """The look hover: the GCS's own thrust command (the SMC hold), the empty vehicle."""
    if c.thrust_probe is not None and stats.payload_mass_kg is None:
        c.thrust_probe.empty.add(thrust_normalized, vz_m_s, t_s)


def note_loaded_hover(c: Controllers, obs: Observation) -> None:
    """The weigh hover: the GCS flies it (`gcs.planner.low_level`: the lift is ours in both modes), so its
    last command is the thrust; else the autopilot's (ATTITUDE_TARGET; NaN, skipped, when not streamed)."""
    if c.thrust_probe is None:
        return
    own_n = c.low_level.last_thrust_n
    thrust = c.fc.mapping.normalise(own_n).thrust if math.isfinite(own_n) else obs.thrust_setpoint
    c.thrust_probe.loaded.add(thrust, obs.velocity_m_s[2], obs.t_s)


def capacity_problem(ctx: GraspContext, payload_kg: float) -> str | None:
    """After the weigh step: can the airframe carry `payload_kg`? None if yes, else the numbers."""
    m, c, ctl = ctx.mission, ctx.mission.control, ctx.controllers
    forces = ctx.stats.contact_forces_n
    f_act = sum(forces) / len(forces) if forces else m.grasp.nominal_force_n
    hold_n = c.hold_per_activation * f_act
    weight_n = payload_kg * _G0
    problems = []
    if weight_n * c.holding_margin > hold_n:
        problems.append(f"holding force {hold_n:.1f} N (activation {f_act:.2f} N x {c.hold_per_activation:g}) "
                        f"/ margin {c.holding_margin:g} carries at most {hold_n / c.holding_margin / _G0:.3f} kg")
    probe = ctl.thrust_probe
    verdict = probe.verdict(payload_kg, _LOAD_CELL_REL * payload_kg + _LOAD_CELL_ABS_KG) if probe else None
    loaded = probe.loaded.point if probe is not None else None
    if loaded is not None and m.vehicle.max_thrust_n is None:
        # the loaded hover is the truth for the feed-forward from now on (file mass + the weighed payload)
        ctl.fc.mapping.reanchor(loaded.thrust, (m.vehicle.mass_kg + payload_kg) * _G0)
    if verdict is not None:
        ctl.thrust_notes.append(verdict.text)
        log.info("thrust: %s", verdict.text)
        if verdict.mass_warning is not None:
            log.warning("%s", verdict.mass_warning)
            ctl.thrust_notes.append(verdict.mass_warning)
        if not verdict.ok:
            problems.append(verdict.text)
    else:
        t_max = ctl.fc.mapping.thrust_max_n
        total_n = (m.vehicle.mass_kg + payload_kg) * _G0
        if total_n * c.thrust_margin > t_max:
            most = t_max / c.thrust_margin / _G0 - m.vehicle.mass_kg
            problems.append(f"thrust {t_max:.1f} N (from the hover thrust parameter and vehicle.mass_kg: no "
                            f"hover thrust measured) / margin {c.thrust_margin:g} carries at most "
                            f"{max(most, 0.0):.3f} kg of payload")
    if not problems:
        return None
    return f"phase lift: weighed {payload_kg:.3f} kg ({weight_n:.2f} N); " + "; ".join(problems)


def thrust_summary(c: Controllers, m: Mission) -> dict[str, Any]:
    """The summary's vehicle figures: the fit (null when it did not run) and what it said."""
    fit = c.thrust_probe.fit if c.thrust_probe is not None else None
    out: dict[str, Any] = {"vehicle_mass_kg": None, "max_thrust_n": None}
    if fit is not None:
        out = {k: (round(v, 4) if math.isfinite(v) else None) for k, v in fit.summary().items()}
        out["vehicle_mass_file_kg"] = m.vehicle.mass_kg
        out["vehicle_mass_error"] = round(fit.mass_kg / m.vehicle.mass_kg - 1.0, 4)
    out["thrust_notes"] = list(c.thrust_notes)
    return out
