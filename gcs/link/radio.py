"""A telemetry radio on the link (sans-IO): its RADIO_STATUS, our own uplink rate, and "saturated".

Theory of operation
-------------------
A SiK radio (and most MAVLink-aware modems) injects RADIO_STATUS into the serial stream about once a
second, from its own identity (SiK: system 51 '3', component 68 'D' = MAV_COMP_ID_TELEMETRY_RADIO;
a router or an autopilot may relay another radio's under its own ids: every source is judged on its
own), unsigned: the codec's whitelist lets it pass on a signed
link (mavlink_dialect.signing.UNSIGNED_WHITELIST). `RadioWatch.handle` folds each one, per source, with
the time it arrived and the GCS's own uplink byte count then (`gcs.link.outbox.Outbox.link_bytes`: every
frame we sent, the simulator's lockstep grants excepted), so the uplink rate is measured over the same
interval as the radio's counters.

The link is saturated when, over the newest `RadioLimits.window_s` of one source's reports (at least two
intervals spanning 60 % of the window):
  * rxerrors grew steadily: by at least `errors_per_s` per second on average, in all intervals but one
    and in at least two (so one burst, a single overrun, is not saturation), or
  * txbuf (the radio's serial buffer, % free) stayed below `low_txbuf_pct` in every report,
and the GCS's own uplink over that span is at least `busy_uplink_b_s` (the load is ours: a GCS flying
100 Hz setpoints offers ~6 kB/s, a 57600-baud SiK radio carries ~5.8 kB/s each way, less on its shared
half-duplex air link). The first such verdict is latched (`verdict`); `evidence()` gives the same
judgement without the uplink condition (preflight: overruns before the flight even starts).

On a SiK radio beside the GCS, txbuf is the room left for what we send (it falls to 0 % when we send
more than the air link carries) and rxerrors counts damaged air packets; the bundled simulator's radio
counts its buffers' overruns in rxerrors and reports the downlink buffer in txbuf
(hil_sim/server/wire.py). Either rule fires on either, so the GCS behaves the same on both. rxerrors
is a uint16 since the radio booted: a smaller value than before is a restart (or a wrap) and counts
from zero.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from gcs.link.setpoints import Target, attitude_thrust_msg, velocity_enu_msg
from mavlink_dialect.codec import MavCodec, MAVLinkMessage, dialect

__all__ = ["RADIO_ADVICE", "RadioLimits", "RadioReport", "RadioWatch", "SIK_57600_B_S", "setpoint_frame_bytes"]

SIK_57600_B_S = 5760.0  # 57600 baud 8N1: what a SiK radio's serial side carries each way [B/s]
RADIO_ADVICE = ("a 57600-baud SiK radio carries ~5.8 kB/s: run the GCS on the companion computer "
                "(docs/hardware.md) or use a faster link (radio serial baud and air rate)")
_UNKNOWN = 255  # RADIO_STATUS rssi/noise: UINT8_MAX is invalid/unknown


@dataclass(frozen=True, slots=True)
class RadioLimits:
    """What counts as a saturated radio link (see the module doc)."""

    window_s: float = 3.0            # the evidence window [s]
    errors_per_s: float = 2.0        # rxerrors growth that is saturation [1/s]
    low_txbuf_pct: int = 20          # txbuf below this in every report of the window [% free]
    busy_uplink_b_s: float = 2000.0  # our own uplink that makes the load ours [B/s]


@dataclass(frozen=True, slots=True)
class RadioReport:
    """One RADIO_STATUS as it arrived: the radio's fields, the arrival time [s] and our uplink bytes then."""

    t_s: float
    system_id: int
    component_id: int
    rssi: int
    remrssi: int
    txbuf_pct: int
    noise: int
    remnoise: int
    rxerrors: int
    fixed: int
    uplink_bytes: int

    @property
    def source(self) -> str:
        return f"system {self.system_id} component {self.component_id}"

    def describe(self) -> str:
        def level(v: int) -> str:
            return "unknown" if v == _UNKNOWN else str(v)

        return (f"RSSI {level(self.rssi)} (remote {level(self.remrssi)}), noise {level(self.noise)} "
                f"(remote {level(self.remnoise)}), txbuf {self.txbuf_pct} % free, rxerrors {self.rxerrors}, "
                f"fixed {self.fixed}")


def setpoint_frame_bytes(*, signed: bool) -> int:
    """The larger of our two offboard setpoint frames (SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET)
    in bytes on the wire, signed (+13) or not: what the control loop sends every tick."""
    codec = MavCodec(245, 190)  # a throwaway: no connection's sequence numbers or signing timestamps move
    target = Target(1, 1)
    frames = (codec.encode(velocity_enu_msg(codec.mav, target, 1, (0.1, 0.2, 0.3), yaw_rate_rad_s=0.1)),
              codec.encode(attitude_thrust_msg(codec.mav, target, 1, (0.9, 0.1, 0.1, 0.1), 0.5)))
    return max(len(f) for f in frames) + (13 if signed else 0)


def _growth(before: int, after: int) -> int:
    """rxerrors added between two reports (a smaller count: the radio restarted, count from zero)."""
    return after - before if after >= before else after


class RadioWatch:
    """The radios heard on the link and the saturation verdict (see the module doc)."""

    def __init__(self, limits: RadioLimits | None = None) -> None:
        self.limits = limits or RadioLimits()
        self._reports: dict[tuple[int, int], deque[RadioReport]] = {}
        self.latest: RadioReport | None = None
        self.verdict: str | None = None  # the first "saturated" reason, latched

    @property
    def seen(self) -> bool:
        return self.latest is not None

    def handle(self, msg: MAVLinkMessage, t_s: float, uplink_bytes: int) -> str | None:
        """Fold one RADIO_STATUS received at ``t_s`` (other types are ignored); return the verdict so far."""
        if not isinstance(msg, dialect.MAVLink_radio_status_message):
            return self.verdict
        r = RadioReport(t_s, msg.get_srcSystem(), msg.get_srcComponent(), int(msg.rssi), int(msg.remrssi),
                        int(msg.txbuf), int(msg.noise), int(msg.remnoise), int(msg.rxerrors), int(msg.fixed),
                        uplink_bytes)
        reports = self._reports.setdefault((r.system_id, r.component_id), deque())
        if reports and t_s < reports[-1].t_s:
            reports.clear()  # the clock went back (a new timebase): start the window again
        reports.append(r)
        while len(reports) > 2 and reports[1].t_s <= t_s - self.limits.window_s - 1e-6:
            reports.popleft()  # keep the newest report at or before the window's start
        self.latest = r
        if self.verdict is None:
            self.verdict = self._judge(reports, busy=True)
        return self.verdict

    def evidence(self) -> str | None:
        """The saturation reason from any radio's newest window, whatever our uplink (preflight)."""
        for reports in self._reports.values():
            if (reason := self._judge(reports, busy=False)) is not None:
                return reason
        return None

    def uplink_b_s(self) -> float | None:
        """Our uplink [B/s] over the newest radio's window (None before two reports)."""
        if self.latest is None:
            return None
        reports = self._reports[(self.latest.system_id, self.latest.component_id)]
        window = self._window(reports)
        if len(window) < 2 or window[-1].t_s <= window[0].t_s:
            return None
        return (window[-1].uplink_bytes - window[0].uplink_bytes) / (window[-1].t_s - window[0].t_s)

    def _window(self, reports: deque[RadioReport]) -> list[RadioReport]:
        newest = reports[-1].t_s
        return [r for r in reports if r.t_s >= newest - self.limits.window_s - 1e-6]

    def _judge(self, reports: deque[RadioReport], *, busy: bool) -> str | None:
        lim = self.limits
        window = self._window(reports)
        if len(window) < 3:
            return None
        first, last = window[0], window[-1]
        span = last.t_s - first.t_s
        if span < 0.6 * lim.window_s:
            return None
        steps = [_growth(a.rxerrors, b.rxerrors) for a, b in zip(window, window[1:], strict=False)]
        errors = sum(steps)
        steady = sum(1 for s in steps if s > 0) >= max(2, len(steps) - 1) and errors >= lim.errors_per_s * span
        full = all(r.txbuf_pct < lim.low_txbuf_pct for r in window)
        uplink = (last.uplink_bytes - first.uplink_bytes) / span
        if not (steady or full) or (busy and uplink < lim.busy_uplink_b_s):
            return None
        what = [f"rxerrors +{errors} in {span:.1f} s ({errors / span:.0f}/s)"] if steady else []
        what.append(f"txbuf {min(r.txbuf_pct for r in window)} % free")
        return (f"radio link saturated: RADIO_STATUS from {last.source} reports {', '.join(what)} while the GCS "
                f"sends {uplink / 1000:.1f} kB/s; {RADIO_ADVICE}")
