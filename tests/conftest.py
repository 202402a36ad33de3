"""Shared pytest configuration: hermetic, headless runs, and the xdist group for PX4's fixed ports.

CI (.ci/run) spreads the suite over the cores with pytest-xdist (`-n auto --dist loadgroup`). A few
tests bind the fixed ports PX4 SITL and its tools use (UDP 14540/14550/14580/18570, TCP 4560, the
camera stream's 5600-5601, mavsdk_server's gRPC 50051); two of them at once would steal each other's
packets. Those tests carry the `px4_ports` marker, or sit in a module listed in PX4_PORT_MODULES,
and this hook gives them one `xdist_group`, so they all run on one worker, one after the other.
tests/test_readme_ci.py fails when a test module starts using a fixed port without being listed.
"""

from __future__ import annotations

import os

import matplotlib
import pytest

matplotlib.use("Agg")

# Compiled solver problems are cached per machine; tests share one cache directory so a
# CI run compiles each formulation once (a file lock serialises concurrent builds across workers).
os.environ.setdefault("AEROGRASP_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "aerograsp"))

PX4_PORTS_GROUP = "px4_ports"

# Test modules that bind PX4's fixed ports somewhere, and which ports (kept by hand, checked by
# tests/test_readme_ci.py::test_every_module_that_binds_a_px4_port_is_grouped).
PX4_PORT_MODULES: dict[str, str] = {
    "test_sim_mavsdk.py": "the simulator on its default links (UDP 14580, 18570), MAVSDK on 14540, mavsdk_server gRPC 50051",
    "test_realtime_connect.py": "`aerograsp sim` with its default camera stream port (TCP 5601)",
    "test_dry_run_e2e.py": "`aerograsp sim --stock` with its default camera stream port (TCP 5601)",
    "test_citizen_realtime.py": "`aerograsp sim` (test_realtime_connect's `_sim`) with its default camera port (TCP 5601)",
    "test_gripper_component_e2e.py": "`aerograsp sim` on its default links (14580/18570/14280) + `aerograsp gripper` on 14030",
    "test_gripper_node_pty.py": "the gripper node's default onboard payload link (UDP 14030)",
    "test_link_errors.py": "a refused/unbindable PX4 port among the bad --connect forms (14540)",
    "test_signing_fuzz.py": "the simulator on its default links (UDP 14580, 18570)",
}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in PX4_PORT_MODULES or item.get_closest_marker(PX4_PORTS_GROUP) is not None:
            item.add_marker(pytest.mark.xdist_group(PX4_PORTS_GROUP))
