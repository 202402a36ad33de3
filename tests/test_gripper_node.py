"""The gripper node's sans-IO core: the MCU line protocol, the component's messages and safety rules, the virtual backend."""

from __future__ import annotations

import math

import pytest

from gripper_node.hardware import Action, Fault
from gripper_node.mcu import McuLink, frame
from gripper_node.node import GripperNode, NodeConfig
from gripper_node.virtual import VirtualGripper, VirtualPayload
from mavlink_dialect import gripper_contract as contract
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MavCodec

AP = MavCodec(1, 1)
GCS = MavCodec(255, 190)


def _wire(codec: MavCodec, msg: mav.MAVLink_message) -> mav.MAVLink_message:
    """Through real bytes, so the source ids are set as on a network."""
    [decoded] = MavCodec(200, 1).feed(codec.encode(msg))
    return decoded


def _ap_heartbeat() -> mav.MAVLink_message:
    return _wire(AP, AP.mav.heartbeat_encode(mav.MAV_TYPE_HEXAROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 3))


def _gcs_heartbeat() -> mav.MAVLink_message:
    return _wire(GCS, GCS.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4))


def _ug(action: int, comp: int = contract.COMPONENT_ID) -> mav.MAVLink_message:
    return _wire(GCS, GCS.mav.ug_gripper_command_encode(1, comp, action))


def _acks(out: list[mav.MAVLink_message]) -> list[tuple[int, int]]:
    return [(m.command, m.result) for m in out if m.get_type() == "COMMAND_ACK"]


def _sample(ms: int, force: str, beta: float, valve: int, flags: int = 0) -> bytes:
    return frame(f"S,{ms},{force},{beta:.3f},{valve},{flags}")


class TestMcuProtocol:
    def test_a_valid_sample_is_read_and_garbage_is_dropped_and_counted(self) -> None:
        link = McuLink()
        link.feed(b"\x00\xffnoise\n$S,1,2.5,1.0,0,0*00\n" + _sample(2, "1.25", 0.5, 1) + b"$S,3,abc,1,0,0*", 0.0)
        link.feed(b"1F\n" + b"x" * 300, 0.01)
        r = link.reading(0.01)
        assert (r.force_n, r.beta, r.close_commanded, r.faults) == (1.25, 0.5, True, Fault.NONE)
        assert link.stats.bad_lines == 4      # noise, bad checksum, bad float, the over-long run

    def test_a_nan_force_is_a_dead_load_cell_never_a_number(self) -> None:
        link = McuLink()
        link.feed(_sample(1, "nan", 1.0, 0), 0.0)
        r = link.reading(0.0)
        assert math.isnan(r.force_n) and r.faults & Fault.LOAD_CELL and not r.force_valid

    def test_silence_marks_the_controller_lost_and_refuses_commands(self) -> None:
        link = McuLink(lost_after_s=0.3)
        assert link.request(Action.CLOSE, 0.0) is not None         # never heard
        link.feed(_sample(1, "0.0", 1.0, 0), 0.0)
        assert link.request(Action.CLOSE, 0.1) is None
        assert link.take_output(0.1) == frame("C") + frame("P")
        r = link.reading(0.5)
        assert r.faults & Fault.CONTROLLER_LOST and math.isnan(r.force_n) and math.isnan(r.beta)


class TestNodeContract:
    def _node(self) -> tuple[GripperNode, McuLink]:
        link = McuLink()
        node = GripperNode(link)
        node.handle(_ap_heartbeat(), 0.0)
        link.feed(_sample(1, "0.0", 1.0, 0), 0.0)
        return node, link

    def test_only_heartbeats_until_it_knows_its_vehicle_then_status_too(self) -> None:
        node = GripperNode(McuLink())
        assert [m.get_type() for m in node.tick(0.0)] == ["HEARTBEAT"]      # announces itself, no status
        node.handle(_gcs_heartbeat(), 0.0)                       # a GCS is not the vehicle
        assert node.system_id is None
        node.handle(_ap_heartbeat(), 0.0)
        out = node.tick(1.0)
        hb = next(m for m in out if m.get_type() == "HEARTBEAT")
        assert (hb.type, hb.autopilot, hb.system_status) == (mav.MAV_TYPE_GRIPPER, mav.MAV_AUTOPILOT_INVALID,
                                                             mav.MAV_STATE_CRITICAL)   # MCU never heard
        st = next(m for m in out if m.get_type() == "UG_GRIPPER_STATUS")
        assert st.flags & mav.UG_GRIPPER_FLAGS_CONTROLLER_LOST and math.isnan(st.force)

    def test_status_rate_is_100_hz_and_heartbeat_1_hz(self) -> None:
        node, link = self._node()
        kinds: list[str] = []
        for i in range(200):
            t = i * 0.005                                        # ticked at 200 Hz
            link.feed(_sample(i, "0.0", 1.0, 0), t)
            kinds += [m.get_type() for m in node.tick(t)]
        assert kinds.count("UG_GRIPPER_STATUS") == 100 and kinds.count("HEARTBEAT") == 1

    def test_close_is_in_progress_then_accepted_when_jammed(self) -> None:
        node, link = self._node()
        node.tick(0.0)
        assert _acks(node.handle(_ug(mav.UG_GRIPPER_ACTION_CLOSE), 0.01)) == [
            (contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_IN_PROGRESS)]
        assert frame("C") in link.take_output(0.02)
        link.feed(_sample(3, "2.0", 0.005, 1), 0.03)
        assert _acks(node.tick(0.03)) == [(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_ACCEPTED)]

    def test_what_it_cannot_do_is_refused(self) -> None:
        node, link = self._node()
        node.tick(0.0)
        assert _acks(node.handle(_ug(9), 0.0)) == [(contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_UNSUPPORTED)]
        bad = _wire(GCS, GCS.mav.command_long_encode(1, contract.COMPONENT_ID, mav.MAV_CMD_DO_GRIPPER, 0,
                                                     1, 7, 0, 0, 0, 0, 0))
        assert _acks(node.handle(bad, 0.0)) == [(mav.MAV_CMD_DO_GRIPPER, mav.MAV_RESULT_DENIED)]
        assert node.handle(_ug(mav.UG_GRIPPER_ACTION_CLOSE, comp=1), 0.0) == []     # for the autopilot
        link.feed(_sample(2, "nan", 1.0, 0), 0.1)
        assert _acks(node.handle(_ug(mav.UG_GRIPPER_ACTION_TARE), 0.1)) == [
            (contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_DENIED)]
        assert _acks(node.handle(_ug(mav.UG_GRIPPER_ACTION_CLOSE), 1.0)) == [
            (contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_TEMPORARILY_REJECTED)]   # MCU silent since 0.1 s

    def test_an_action_that_never_completes_fails_after_the_timeout(self) -> None:
        link = McuLink(lost_after_s=1e9)
        node = GripperNode(link, NodeConfig(system_id=1, action_timeout_s=2.0))
        link.feed(_sample(1, "0.0", 1.0, 0), 0.0)
        node.tick(0.0)
        node.handle(_ug(mav.UG_GRIPPER_ACTION_CLOSE), 0.0)
        acks = [a for i in range(1, 301) for a in _acks(node.tick(i * 0.01))]
        assert acks[-1] == (contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_FAILED)
        assert acks.count((contract.UG_COMMAND_ACK_ID, mav.MAV_RESULT_IN_PROGRESS)) == 1   # at 1 s


class TestVirtualBackend:
    @staticmethod
    def _at(g: VirtualGripper, x_n: float, y_e: float, z_d: float) -> None:
        for _ in range(40):                                       # past the altitude low-pass
            g.observe_local_position_ned(x_n, y_e, z_d)

    def _descend_and_grasp(self, g: VirtualGripper) -> float:
        """Hover the membrane 2 cm into the payload's top, jam for 25 s, lift 1 m; the force after."""
        p = g.payload
        z_contact = p.z_m + p.height_m + 0.109                    # membrane's lowest point on the top
        self._at(g, p.y_m, p.x_m, -(z_contact - 0.02))
        assert g.reading(0.0).force_n > 0.5
        g.request(Action.CLOSE, 0.0)
        t = 0.0
        while t < 25.0:                                           # follow the shrinking membrane down
            t += 0.05
            self._at(g, p.y_m, p.x_m, -(z_contact - 0.02 - 0.0408 * (1.0 - g.ug.beta)))
            g.reading(t)
        assert g.logic.attached
        self._at(g, p.y_m, p.x_m, -(z_contact + 1.0))
        return g.reading(t + 0.1).force_n

    def test_a_grasp_over_the_payload_attaches_and_the_cell_reads_its_weight(self) -> None:
        g = VirtualGripper(VirtualPayload(10.2, -3.4, 0.0, mass_kg=0.2), noise_n=0.0)
        assert self._descend_and_grasp(g) == pytest.approx(-0.2 * 9.80665)
        g.request(Action.OPEN, 30.0)
        g.reading(31.0)
        assert not g.logic.attached and g.payload.x_m == pytest.approx(10.2)   # dropped where the vehicle is

    def test_without_telemetry_the_cell_reads_nan_and_away_from_the_payload_zero(self) -> None:
        g = VirtualGripper(VirtualPayload(0.0, 0.0), noise_n=0.0)
        assert math.isnan(g.reading(0.0).force_n) and g.reading(0.0).faults & Fault.LOAD_CELL
        self._at(g, 5.0, 5.0, -0.2)
        assert g.reading(0.1).force_n == 0.0 and g.reading(0.1).faults == Fault.SIMULATED

    def test_the_altitude_is_low_passed_so_an_estimate_jump_is_no_force_spike(self) -> None:
        g = VirtualGripper(VirtualPayload(0.0, 0.0), noise_n=0.0)
        top = 0.08 + 0.109
        self._at(g, 0.0, 0.0, -(top - 0.005))                      # 5 mm into the payload
        f_steady = g.reading(0.0).force_n
        g.observe_local_position_ned(0.0, 0.0, -(top - 0.045))     # one sample 4 cm deeper (EKF jump)
        assert g.reading(0.01).force_n < 3.0 * f_steady + 1.0


def test_the_cli_default_component_id_is_the_contracts() -> None:
    from gripper_node.args import DEFAULT_COMPONENT_ID

    assert DEFAULT_COMPONENT_ID == contract.COMPONENT_ID
