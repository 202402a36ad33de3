"""The simulator camera's EGL fast path: pybullet's eglRenderer shadow-map pass is switched off.

pybullet 3.2.7's EGL plugin ignores ``shadow=0`` and clears a 4096x4096 shadow-depth texture on
every frame (about 50 ms of the 60 ms a 320x240 frame cost here). ``hil_sim.physics.camera`` clears the
plugin's ``useShadowMap`` flag after loading it; this test fails if a pybullet upgrade moves the flag,
so the regression is seen here and not as a ten-times slower simulator.
"""

from __future__ import annotations

import importlib.util

import pybullet as p
import pytest

from hil_sim.physics import camera


@pytest.fixture(name="egl_client")
def fixture_egl_client():
    cid = p.connect(p.DIRECT)
    try:
        if not camera.load_egl_plugin(cid):
            pytest.skip("pybullet's eglRenderer plugin does not load here")
        yield cid
    finally:
        camera.unload_egl_plugin(cid)
        p.disconnect(cid)


class TestEglShadowMapSwitch:
    def test_that_the_loaded_plugin_has_its_shadow_map_pass_disabled(self, egl_client: int) -> None:
        spec = importlib.util.find_spec("eglRenderer")
        assert spec is not None and spec.origin is not None
        # Idempotent: the flag is already 0 after load_egl_plugin, and reads back as a valid flag.
        assert camera.disable_egl_shadow_map(spec.origin) is True

    def test_that_a_library_without_the_flag_is_left_alone(self, tmp_path) -> None:
        fake = tmp_path / "not_elf.so"
        fake.write_bytes(b"this is not an ELF file")
        assert camera.disable_egl_shadow_map(str(fake)) is False
