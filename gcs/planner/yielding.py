"""The yield rule alone (sans-IO): a mode the GCS did not command, once it flies the vehicle, is someone else's.

DESIGN.md "yields to the pilot": from the first commanded mode or arm on (`Supervision.in_control`), or
once the vehicle is seen in external control, a change to a mode the GCS did not command while armed
ends the GCS's control on the HEARTBEAT that shows it. `mode_yield` applies it to one (time, mode,
armed) reading and returns the event that ends the flight: `GroundStationTakeover`, `PilotTakeover` or
`FailsafeEngaged`, decided from the link's evidence (`Supervision.attribute`, gcs.planner.attribution)
or else from the mode alone. The mission runner's watch (`watch.py`) and `aerograsp identify`
(`gcs/sysid/guard.py`) both use it, so both yield alike.
"""

from __future__ import annotations

from gcs.autopilot import FlightMode
from gcs.planner import events as ev
from gcs.planner.phase_state import Supervision

__all__ = ["mode_yield", "takeover_event"]


def mode_yield(sv: Supervision, t_s: float, mode: FlightMode, armed: bool) -> ev.Event | None:
    """Fold one reading into `sv`; the takeover it shows, if any (None: ours, unchanged or not yet in control)."""
    if mode == FlightMode.EXTERNAL:  # we fly it: from now on any other mode is someone else's
        sv.external_seen = sv.in_control = True
        sv.commanded_modes.add(FlightMode.EXTERNAL)
    if mode in (FlightMode.UNKNOWN, sv.last_mode):
        return None
    previous, sv.last_mode = sv.last_mode, mode
    uncommanded = mode not in sv.commanded_modes and previous is not FlightMode.UNKNOWN
    if uncommanded and sv.in_control and armed:
        return takeover_event(sv, t_s, mode)
    return None


def takeover_event(sv: Supervision, t_s: float, mode: FlightMode) -> ev.Event:
    """Who took the vehicle to `mode`: from the wire's evidence when the IO layer gives it
    (gcs.planner.attribution), else from the mode alone."""
    name = str(mode)
    a = sv.attribute(name, mode.pilot) if sv.attribute is not None else None
    if a is None:
        return ev.PilotTakeover(t_s, name) if mode.pilot else ev.FailsafeEngaged(t_s, name)
    if a.kind == "ground_station_takeover":
        return ev.GroundStationTakeover(t_s, name, a.reason)
    return ev.PilotTakeover(t_s, name, a.reason) if a.kind == "pilot_takeover" \
        else ev.FailsafeEngaged(t_s, name, a.reason)
