"""The committed dialect module is exactly what mavgen makes from the XML; ids are private."""

from __future__ import annotations

import pytest

from mavlink_dialect import generate, jamming_gripper


class TestDialect:
    @pytest.mark.slow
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
