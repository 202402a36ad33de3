"""Plots of a scenario run in the style of the paper's Figs. 7-9 (matplotlib, Agg backend).

Left: the 3-D path with the body +x direction (red) and the camera's optical axis (green) every
second, the visual target and the obstacle ellipses as cylinders. Right: position and yaw, the FoV
state (image coordinates s_x, s_y against the FoV bounds, in view or not), and the inputs.
`plot_run` takes any record shaped like `scenarios.mpc.ScenarioRun` (`PlottableRun`), so this module
does not import the scenarios it draws.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from gcs.mpc.config import MpcConfig
from gcs.mpc.obstacles import Ellipse

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PlottableRun", "PlottableSpec", "plot_run"]


class PlottableSpec(Protocol):
    """What the plot reads of a scenario's definition."""

    @property
    def name(self) -> str: ...
    @property
    def p_vis_m(self) -> tuple[float, float, float]: ...
    @property
    def obstacles(self) -> tuple[Ellipse, ...]: ...


class PlottableRun(Protocol):
    """What the plot reads of a closed-loop record: states (K + 1, 8), inputs (K, 4), in_fov (K + 1)."""

    @property
    def spec(self) -> PlottableSpec: ...
    @property
    def config(self) -> MpcConfig: ...
    @property
    def solver(self) -> str: ...
    @property
    def states(self) -> NDArray[np.float64]: ...
    @property
    def inputs(self) -> NDArray[np.float64]: ...
    @property
    def in_fov(self) -> NDArray[np.bool_]: ...


def _image_coords(run: PlottableRun) -> NDArray[np.float64]:
    """(s_x, s_y) of the target at every state (nan when it is behind the camera)."""
    cam = run.config.camera
    r_cb = cam.rotation_body_cam().T
    out = []
    for x in run.states:
        c, s = math.cos(x[3]), math.sin(x[3])
        d = np.asarray(run.spec.p_vis_m) - x[:3]
        p_c = r_cb @ (np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]) - np.asarray(cam.offset_body_m))
        out.append((p_c[0] / p_c[2], p_c[1] / p_c[2]) if p_c[2] > 1e-3 else (np.nan, np.nan))
    return np.array(out)


def _plot_path(fig: Figure, run: PlottableRun) -> None:
    """The left half: the 3-D path, heading and optical axis every second, target, obstacles; equal scales."""
    xs = run.states
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(xs[:, 0], xs[:, 1], xs[:, 2], "k-", lw=1.2, label="path")
    step = max(1, round(1.0 / run.config.ts_s))
    r_bc = run.config.camera.rotation_body_cam()
    for x in xs[::step]:
        c, s = math.cos(x[3]), math.sin(x[3])
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        fwd = rz @ np.array([0.3, 0.0, 0.0])
        opt = rz @ r_bc[:, 2] * 0.4
        ax.plot([x[0], x[0] + fwd[0]], [x[1], x[1] + fwd[1]], [x[2], x[2] + fwd[2]], "r-", lw=1.5)
        ax.quiver(x[0], x[1], x[2], opt[0], opt[1], opt[2], color="g", lw=1.0, arrow_length_ratio=0.3)
    ax.scatter(*run.spec.p_vis_m, color="g", s=60, marker="o", label="visual target")
    ang = np.linspace(0.0, 2.0 * math.pi, 60)
    for o in run.spec.obstacles:
        ex, ey = o.x_m + 0.5 * o.sx_m * np.cos(ang), o.y_m + 0.5 * o.sy_m * np.sin(ang)
        for zz in (0.0, float(xs[:, 2].max())):
            ax.plot(ex, ey, zz, color="tab:orange", lw=1.0)
    if run.spec.name in ("1", "2"):
        ax.plot(2 * np.cos(ang), 2 * np.sin(ang), np.ones_like(ang), "b--", lw=0.8, label="reference")
    pts = np.vstack([xs[:, :3], np.asarray(run.spec.p_vis_m)[None, :]])
    lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
    lo[2] = min(0.0, lo[2])
    pad = np.maximum(0.0, 2.0 - (hi - lo)) / 2.0  # at least 2 m per axis
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # equal scale on all axes, so directions read true
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"Scenario {run.spec.name} ({run.solver})")
    ax.legend(loc="upper left", fontsize=8)


def _plot_signals(fig: Figure, run: PlottableRun) -> None:
    """The right column: pose, the target's image coordinates against the FoV, the inputs."""
    xs, t = run.states, np.arange(len(run.states)) * run.config.ts_s
    cam = run.config.camera
    a1 = fig.add_subplot(3, 2, 2)
    for i, lab in enumerate(("x", "y", "z")):
        a1.plot(t, xs[:, i], label=f"{lab} [m]")
    a1.plot(t, np.degrees(np.unwrap(xs[:, 3])) / 100.0, label="yaw [100 deg]")
    a1.set_ylabel("pose")
    a1.legend(fontsize=7, ncol=4)
    a1.grid(alpha=0.3)
    a2 = fig.add_subplot(3, 2, 4)
    s_img = _image_coords(run)
    a2.plot(t, s_img[:, 0], label="s_x")
    a2.plot(t, s_img[:, 1], label="s_y")
    for b, st in ((cam.half_tan_h, "C0"), (cam.half_tan_v, "C1")):
        a2.axhline(b, color=st, ls=":", lw=0.8)
        a2.axhline(-b, color=st, ls=":", lw=0.8)
    a2.fill_between(t, -1.5, 1.5, where=~run.in_fov, color="red", alpha=0.1, label="target out of view")
    a2.set_ylim(-1.5, 1.5)
    a2.set_ylabel("image s [-]")
    a2.legend(fontsize=7, ncol=3)
    a2.grid(alpha=0.3)
    a3 = fig.add_subplot(3, 2, 6)
    tu = t[:-1]
    for i, lab in enumerate(("u_x [m/s]", "u_y [m/s]", "u_z [m/s]", "u_yaw [rad/s]")):
        a3.step(tu, run.inputs[:, i], where="post", label=lab)
    a3.set_xlabel("t [s]")
    a3.set_ylabel("input")
    a3.legend(fontsize=7, ncol=4)
    a3.grid(alpha=0.3)


def plot_run(run: PlottableRun, path: Path) -> None:
    """Write the figure for one closed-loop run to path (PNG, PDF or SVG by suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 7))
    _plot_path(fig, run)
    _plot_signals(fig, run)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
