"""The committed dialect module is exactly what mavgen makes from the XML; ids are private."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from mavlink_dialect import generate, jamming_gripper
from mavlink_dialect.codec import MavCodec


class TestDialect:
    def test_that_the_committed_module_equals_a_fresh_mavgen_output(self, tmp_path) -> None:
        fresh = generate.generate(tmp_path / "jamming_gripper.py")
        assert fresh.read_bytes() == generate.MODULE.read_bytes(), (
            "mavlink_dialect/jamming_gripper.py is stale: run python -m mavlink_dialect.generate")

    def test_that_our_message_ids_collide_with_nothing_in_all_xml(self) -> None:
        from pymavlink.dialects.v20 import all as all_dialect

        ours = {jamming_gripper.MAVLINK_MSG_ID_UG_GRIPPER_STATUS, jamming_gripper.MAVLINK_MSG_ID_UG_GRIPPER_COMMAND,
                jamming_gripper.MAVLINK_MSG_ID_UG_SIM_LOCKSTEP}
        assert ours == {53200, 53201, 53202}
        assert not ours & set(all_dialect.mavlink_map)
        assert ours <= set(jamming_gripper.mavlink_map)

    def test_that_common_messages_are_included(self) -> None:
        for name in ("HEARTBEAT", "COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
            assert hasattr(jamming_gripper, f"MAVLINK_MSG_ID_{name}")


_C_PROGRAM = r"""
#include <stdio.h>
#include "jamming_gripper/mavlink.h"
int main(void) {
    mavlink_message_t msg;
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    mavlink_msg_ug_gripper_status_pack(1, 1, &msg, 4200000ULL, -1.5f, 0.25f, 0.2f,
                                       UG_GRIPPER_STATE_CLOSED, 1, UG_GRIPPER_ACTION_CLOSE,
                                       UG_GRIPPER_FLAGS_LOAD_CELL_FAULT);
    uint16_t n = mavlink_msg_to_send_buffer(buf, &msg);
    fwrite(buf, 1, n, stdout);
    return 0;
}
"""


class TestDialectForC:
    @pytest.mark.slow
    def test_that_the_documented_c_build_makes_frames_our_python_codec_decodes(self, tmp_path) -> None:
        # docs/mavlink_dialect.md: the XML beside common.xml, mavgen --lang=C --wire-protocol=2.0
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            pytest.skip("no C compiler")
        defs = tmp_path / "message_definitions" / "v1.0"
        defs.mkdir(parents=True)
        for name in ("common.xml", "standard.xml", "minimal.xml"):
            shutil.copy(generate._PYMAVLINK_XML_DIR / name, defs / name)
        shutil.copy(generate.XML, defs / "jamming_gripper.xml")
        include = tmp_path / "include"
        subprocess.run([sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=C", "--wire-protocol=2.0",
                        f"--output={include}", str(defs / "jamming_gripper.xml")],
                       check=True, capture_output=True, timeout=120)
        (tmp_path / "probe.c").write_text(_C_PROGRAM)
        subprocess.run([cc, "-I", str(include), "-o", str(tmp_path / "probe"), str(tmp_path / "probe.c")],
                       check=True, capture_output=True, timeout=120)
        frame = subprocess.run([str(tmp_path / "probe")], check=True, capture_output=True, timeout=30).stdout
        [msg] = MavCodec(255, 190).feed(frame)
        assert msg.get_type() == "UG_GRIPPER_STATUS"
        assert (msg.time_usec, msg.force, msg.beta, msg.state, msg.payload_attached, msg.last_action) == (
            4200000, -1.5, 0.25, jamming_gripper.UG_GRIPPER_STATE_CLOSED, 1, jamming_gripper.UG_GRIPPER_ACTION_CLOSE)
        assert msg.flags == jamming_gripper.UG_GRIPPER_FLAGS_LOAD_CELL_FAULT  # the extension field
