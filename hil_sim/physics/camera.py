"""The simulator's D435-like RGB-D camera, rendered by pybullet.

`CameraRenderer(client_id, spec).render(cam_pos_enu, R_world_cam, t_us)` returns a
`CameraFrame` (the type the GCS decodes, from `aerocommon.camera.wire`). The camera pose is
given in world ENU with R_world_cam's columns the optical frame's axes (x image right, y down,
z optical axis); `camera_pose_world` computes it from the vehicle pose and the mount in the
`CameraConfig`.

Renderer: pybullet's EGL renderer plugin (ER_BULLET_HARDWARE_OPENGL, which runs on Mesa's
software OpenGL where no GPU exists) when it loads, else TinyRenderer; the choice is logged.
The plugin only sees bodies created after it was loaded, so call `load_egl_plugin(client_id)`
right after `pybullet.connect`, before building the world (a renderer created on an empty world
loads it itself; on a populated world without the plugin, "auto" falls back to TinyRenderer).
Shadows and the segmentation mask are off (neither is needed and both cost time). The plugin
ignores getCameraImage's `shadow=0` and renders a 4096x4096 shadow map every frame (~55 ms of a
60 ms 320x240 frame on llvmpipe, most of it clearing that depth texture); `load_egl_plugin`
switches that pass off by clearing the plugin's `useShadowMap` flag, found in the module's ELF
symbol table (logged; skipped if the symbol is missing, so a changed plugin build only gets
slower, never wrong). Pixels are
square only if the FoVs match the aspect ratio: the projection matrix is built from fx and fy
directly, so the image matches the intrinsics sent with it either way.

Depth is the z-buffer converted to metres along the optical axis; beyond the configured range
it reads 0 (invalid), as a RealSense does. Optional noise: RGB Gaussian counts and depth
Gaussian proportional to the depth, from a seeded generator (deterministic runs); drawn once
into pools read at a random offset per frame (fresh draws would cost more than the render).
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import logging
import os
import struct
from typing import cast

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerocommon.camera.config import CameraConfig
from aerocommon.camera.wire import CameraFrame, Intrinsics
from aerocommon.frames import camera_to_body_rotation, quat_to_rotation
from hil_sim.physics.bullet import c_output_to_log, p

__all__ = ["CameraFrame", "CameraRenderer", "camera_pose_world", "disable_egl_shadow_map", "load_egl_plugin",
           "unload_egl_plugin"]

log = logging.getLogger(__name__)

# The z-buffer's near/far planes relative to the valid depth range: a little margin on both
# sides so that the valid range is never clipped by the frustum.
_NEAR_FACTOR = 0.5
_FAR_FACTOR = 1.5
# Extra noise samples beyond one frame: the per-frame offset is drawn from this range.
_POOL_SLACK = 9973
# Optical frame (x right, y down, z forward) -> OpenGL eye frame (x right, y up, z backward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0])


# Clients that have the EGL plugin loaded (pybullet offers no query for it).
_EGL_CLIENTS: set[int] = set()


def load_egl_plugin(client_id: int) -> bool:
    """Load pybullet's EGL renderer plugin into a client; False when it is unavailable.

    Call it before creating any body: the plugin renders only bodies created after it.
    """
    if client_id in _EGL_CLIENTS:
        return True
    # importlib's find_spec, not pkgutil.get_loader (deprecated in 3.12, gone in 3.14).
    found = importlib.util.find_spec("eglRenderer")
    if found is None or found.origin is None:
        return False
    filename = found.origin
    with c_output_to_log("pybullet's EGL renderer plugin"):  # 'EGL device choice ...' banners
        plugin_id = p.loadPlugin(filename, "_eglRendererPlugin", physicsClientId=client_id)
    if plugin_id < 0:
        return False
    _EGL_CLIENTS.add(client_id)
    disable_egl_shadow_map(filename)
    return True


@functools.cache
def _elf_symbols(filename: str, names: tuple[str, ...]) -> dict[str, tuple[int, int, str]]:
    """{name: (st_value, st_size, section name)} of ELF64 .symtab symbols in `names`."""
    with open(filename, "rb") as fh:
        data = fh.read()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:  # ELF64, little-endian
        return {}
    (shoff,) = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]

    def cstr(off: int) -> str:
        return data[off : data.index(b"\0", off)].decode("ascii", "replace")

    shstr_off = sections[shstrndx][4]
    found: dict[str, tuple[int, int, str]] = {}
    for sec in sections:
        if sec[1] != 2:  # SHT_SYMTAB
            continue
        str_off = sections[sec[6]][4]
        for i in range(sec[5] // 24):
            st_name, _info, _other, st_shndx, st_value, st_size = struct.unpack_from(
                "<IBBHQQ", data, sec[4] + 24 * i
            )
            name = cstr(str_off + st_name)
            if name in names and 0 < st_shndx < shnum:
                found[name] = (st_value, st_size, cstr(shstr_off + sections[st_shndx][0]))
    return found


def disable_egl_shadow_map(filename: str) -> bool:
    """Clear the loaded eglRenderer plugin's `useShadowMap` flag (see the module docstring)."""
    try:
        syms = _elf_symbols(filename, ("useShadowMap", "PyInit_eglRenderer"))
        flag, anchor = syms.get("useShadowMap"), syms.get("PyInit_eglRenderer")
        if flag is None or anchor is None or flag[1] != 1 or flag[2] != ".data":
            log.warning("camera: eglRenderer has no useShadowMap flag; its shadow-map pass stays on (slow)")
            return False
        # RTLD_NOLOAD: only the copy pybullet loaded, never a second one.
        lib = ctypes.CDLL(filename, mode=os.RTLD_NOW | os.RTLD_NOLOAD)
        bias = cast("int", ctypes.cast(lib.PyInit_eglRenderer, ctypes.c_void_p).value) - anchor[0]
        use_shadow_map = ctypes.c_uint8.from_address(bias + flag[0])
        if use_shadow_map.value not in (0, 1):
            log.warning("camera: eglRenderer's useShadowMap reads %d, left alone", use_shadow_map.value)
            return False
        if use_shadow_map.value:
            use_shadow_map.value = 0
            log.info("camera: eglRenderer's 4096x4096 shadow-map pass disabled (shadows are off)")
        return True
    except (OSError, ValueError, AttributeError, struct.error) as exc:
        log.warning("camera: could not disable eglRenderer's shadow-map pass: %s", exc)
        return False


def unload_egl_plugin(client_id: int) -> None:
    """Forget a client's plugin (call before `pybullet.disconnect`, as client ids are reused)."""
    _EGL_CLIENTS.discard(client_id)


def camera_pose_world(
    body_pos_enu_m: ArrayLike, q_world_body_wxyz: ArrayLike, spec: CameraConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(camera position in world ENU [m], R_world_cam) of a camera mounted per `spec`."""
    r_world_body = quat_to_rotation(q_world_body_wxyz)
    r_body_cam = camera_to_body_rotation(spec.mount_yaw_deg, spec.mount_pitch_down_deg)
    pos = np.asarray(body_pos_enu_m, dtype=float) + r_world_body @ np.asarray(spec.mount_pos_body_m)
    return pos, r_world_body @ r_body_cam


class CameraRenderer:
    """Renders `CameraFrame`s from a pybullet world.

    Args:
        client_id: the pybullet physicsClientId of the world to look at.
        spec: size, FoV, depth range, noise and renderer choice.
        seed: seed of the noise generator.
    """

    def __init__(self, client_id: int, spec: CameraConfig, seed: int = 0) -> None:
        self._client = client_id
        self._spec = spec
        self._rng = np.random.default_rng(seed)
        self._seq = 0
        # Noise is drawn once into pools and read at a random offset per frame: drawing fresh
        # Gaussians for 640x480x3 pixels costs ~20 ms a frame, the pools ~1 ms.
        n_px = spec.width_px * spec.height_px
        rgb_noise = np.round(
            self._rng.standard_normal(3 * n_px + _POOL_SLACK, dtype=np.float32)
            * np.float32(spec.rgb_noise_std)
        )
        # Split into saturating uint8 add and subtract parts (cv2.add/subtract clip at 0 and 255).
        self._rgb_pool_add = np.clip(rgb_noise, 0, 255).astype(np.uint8)
        self._rgb_pool_sub = np.clip(-rgb_noise, 0, 255).astype(np.uint8)
        self._depth_pool = (
            1.0
            + self._rng.standard_normal(n_px + _POOL_SLACK, dtype=np.float32)
            * np.float32(spec.depth_noise_rel)
        ).astype(np.float32)
        self.intrinsics = Intrinsics.from_fov(spec.width_px, spec.height_px, spec.hfov_deg, spec.vfov_deg)
        self._near = spec.depth_min_m * _NEAR_FACTOR
        self._far = spec.depth_max_m * _FAR_FACTOR
        self._projection = self._projection_matrix()
        self.renderer_name = "tiny"
        self._renderer = p.ER_TINY_RENDERER
        if spec.renderer in ("auto", "egl"):
            empty_world = p.getNumBodies(physicsClientId=client_id) == 0
            if client_id in _EGL_CLIENTS or (empty_world and load_egl_plugin(client_id)):
                self.renderer_name = "egl"
                self._renderer = p.ER_BULLET_HARDWARE_OPENGL
            elif spec.renderer == "egl":
                why = "did not load" if empty_world else "was not loaded before the world was built"
                msg = f"camera renderer 'egl': pybullet's eglRenderer plugin {why} (client {client_id})"
                raise RuntimeError(msg)
            elif not empty_world:
                log.warning("camera: EGL plugin not loaded before the world was built; using TinyRenderer")
        log.info("camera renderer: %s (%dx%d)", self.renderer_name, spec.width_px, spec.height_px)

    @property
    def spec(self) -> CameraConfig:
        """The camera's configuration."""
        return self._spec

    def _projection_matrix(self) -> list[float]:
        # OpenGL frustum from fx, fy (not pybullet's FoV helper, which forces square pixels).
        k, n, f = self.intrinsics, self._near, self._far
        m = np.zeros((4, 4))
        m[0, 0] = 2.0 * k.fx_px / k.width_px
        m[1, 1] = 2.0 * k.fy_px / k.height_px
        m[2, 2] = -(f + n) / (f - n)
        m[2, 3] = -2.0 * f * n / (f - n)
        m[3, 2] = -1.0
        return m.flatten(order="F").tolist()

    @staticmethod
    def _view_matrix(cam_pos_enu: NDArray[np.float64], r_world_cam: NDArray[np.float64]) -> list[float]:
        r_world_gl = r_world_cam @ _CV_TO_GL
        m = np.eye(4)
        m[:3, :3] = r_world_gl.T
        m[:3, 3] = -r_world_gl.T @ cam_pos_enu
        return m.flatten(order="F").tolist()

    def render(self, cam_pos_enu: ArrayLike, r_world_cam: ArrayLike, t_us: int) -> CameraFrame:
        """Render one frame seen from the given camera pose, stamped with vehicle time t_us."""
        pos = np.asarray(cam_pos_enu, dtype=float)
        rot = np.asarray(r_world_cam, dtype=float)
        k = self.intrinsics
        _, _, rgba, zbuf, _ = p.getCameraImage(
            k.width_px,
            k.height_px,
            self._view_matrix(pos, rot),
            self._projection,
            renderer=self._renderer,
            shadow=0,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self._client,
        )
        rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (k.height_px, k.width_px, 4))[:, :, :3]
        zb = np.reshape(np.asarray(zbuf, dtype=np.float32), (k.height_px, k.width_px))
        n, f = self._near, self._far
        depth = (f * n / (f - (f - n) * zb)).astype(np.float32)
        spec = self._spec
        if spec.depth_noise_rel > 0.0:
            o = int(self._rng.integers(_POOL_SLACK))
            depth *= self._depth_pool[o : o + depth.size].reshape(depth.shape)
        depth[(depth < spec.depth_min_m) | (depth > spec.depth_max_m)] = 0.0
        if spec.rgb_noise_std > 0.0:
            o = int(self._rng.integers(_POOL_SLACK))
            plus = self._rgb_pool_add[o : o + rgb.size].reshape(rgb.shape)
            minus = self._rgb_pool_sub[o : o + rgb.size].reshape(rgb.shape)
            rgb = cast("NDArray[np.uint8]", cv2.subtract(cv2.add(np.ascontiguousarray(rgb), plus), minus))
        else:
            rgb = np.ascontiguousarray(rgb)
        frame = CameraFrame(int(t_us), self._seq, k, rgb, depth)
        self._seq += 1
        return frame
