"""PX4's parameter protocol on the simulated autopilot: PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET.

Answers with PARAM_VALUE as PX4 does (integers encoded bytewise in the float's bits,
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); an unknown name or a refused value gets a STATUSTEXT.
The values live in the commander (:attr:`~hil_sim.px4.commander.Commander.params`); the flight stack's
(MPC_THR_HOVER, THR_MDL_FAC, the MPC_* limits) also go to it, which obeys them from then on. Sans-IO: answers go to an
:class:`~hil_sim.px4.outbox.Outbox`.
"""

from __future__ import annotations

import struct

from hil_sim.px4.commander import Commander
from hil_sim.px4.flight_stack import FlightStack
from hil_sim.px4.outbox import SEV_WARNING, Outbox
from hil_sim.px4.params import ParamSpec
from mavlink_dialect import jamming_gripper as mav

__all__ = ["ParamMessage", "ParamProtocol"]

ParamMessage = (mav.MAVLink_param_request_list_message | mav.MAVLink_param_request_read_message
                | mav.MAVLink_param_set_message)


class ParamProtocol:
    """The parameters ``specs`` offered on the wire, stored in ``commander.params``.

    Args:
        out: where PARAM_VALUE and STATUSTEXT go.
        encoder: the autopilot's pymavlink encoder.
        commander: holds the values (and clamps them to their ranges).
        specs: the parameters offered, in index order.
        flight: the flight stack that obeys its parameters.
    """

    def __init__(self, out: Outbox, encoder: mav.MAVLink, commander: Commander, specs: tuple[ParamSpec, ...],
                 flight: FlightStack) -> None:
        self._out = out
        self._mav = encoder
        self._commander = commander
        self.specs = specs
        self._names = [s.name for s in specs]
        self._flight = flight

    def set_checked(self, name: str, value: float) -> float:
        """Set a parameter (clamped); the flight stack's own reach it. Raises ValueError/KeyError."""
        v = self._commander.set_param(name, value)
        self._flight.set_param(name, v)
        return v

    def value_msg(self, index: int) -> mav.MAVLink_param_value_message:
        """PARAM_VALUE of the ``index``-th parameter."""
        spec = self.specs[index]
        v = self._commander.params[spec.name]
        if spec.kind == "i":  # PX4 encodes integers bytewise in the float's bits
            wire = struct.unpack("<f", struct.pack("<i", int(v)))[0]
            ptype = mav.MAV_PARAM_TYPE_INT32
        else:
            wire, ptype = v, mav.MAV_PARAM_TYPE_REAL32
        return self._mav.param_value_encode(spec.name.encode(), wire, ptype, len(self.specs), index)

    def handle(self, msg: ParamMessage) -> None:
        """Answer one parameter request."""
        out, names = self._out, self._names
        if isinstance(msg, mav.MAVLink_param_request_list_message):
            for i in range(len(self.specs)):
                out.send(self.value_msg(i))
            return
        raw_id: bytes | str = msg.param_id
        pid = raw_id if isinstance(raw_id, str) else raw_id.decode(errors="replace")
        pid = pid.rstrip("\x00")
        if isinstance(msg, mav.MAVLink_param_request_read_message):
            idx = int(msg.param_index)
            if idx < 0:
                idx = names.index(pid) if pid in names else -1
            if 0 <= idx < len(names):
                out.send(self.value_msg(idx))
            else:
                out.statustext(f"Param {pid!r} (index {msg.param_index}) unknown", SEV_WARNING)
            return
        if pid not in names:
            out.statustext(f"Param {pid!r} unknown", SEV_WARNING)
            return
        spec = self.specs[names.index(pid)]
        value = float(msg.param_value)
        if spec.kind == "i" and msg.param_type != mav.MAV_PARAM_TYPE_REAL32:
            value = float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
        try:
            self.set_checked(pid, value)
        except ValueError as exc:
            out.statustext(f"Param set refused: {exc}")
        out.send(self.value_msg(names.index(pid)))
