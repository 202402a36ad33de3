"""Plots of a flight log in the style of the paper's Figs. 10c, 11, 12 and 13 (matplotlib, Agg).

`draw_all(log_dir)` reads `signals.csv`, the copy of the mission (`mission.yaml`) and writes
`path.png` (Fig. 10c: path, payload path, obstacles as ellipses, S and D), `velocities.png`
(Fig. 11: commanded vs actual velocities), `force.png` (Fig. 12: f_m, reference, beta, phases) and
`position.png` (Fig. 13: xy, yaw, altitude). `aerograsp plot LOG_DIR` calls `main`.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Ellipse

from aerocommon.constants import ExitCode
from gcs.flightlog.signals import read_signals

__all__ = ["PLOT_FILES", "draw_all", "main"]

PLOT_FILES = ("path.png", "velocities.png", "force.png", "position.png")
_TEAL, _GREEN = "#008080", "#2ca02c"


def _phase_spans(t: np.ndarray, phase: np.ndarray) -> list[tuple[str, float, float]]:
    spans: list[tuple[str, float, float]] = []
    if t.size == 0:
        return spans
    start = 0
    for i in range(1, t.size + 1):
        if i == t.size or phase[i] != phase[start]:
            spans.append((str(phase[start]), float(t[start]), float(t[i - 1])))
            start = i
    return spans


def _shade_phases(ax: plt.Axes, spans: list[tuple[str, float, float]], label: bool) -> None:
    colors = {"contact": "#ffe08a", "close": "#ffb347", "lift": "#c6e2ff", "release": "#d5f5d5"}
    for name, a, b in spans:
        if name in colors:
            ax.axvspan(a, b, color=colors[name], alpha=0.5, lw=0)
            if label:
                ax.text((a + b) / 2, 1.0, name, transform=ax.get_xaxis_transform(), ha="center",
                        va="bottom", fontsize=7)


def _path(sig: dict[str, np.ndarray], mission: object | None, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(10, 6))
    if mission is not None:
        for o in mission.obstacles:  # type: ignore[attr-defined]
            ax.add_patch(Ellipse(o.center_m, 2 * o.semi_axes_m[0], 2 * o.semi_axes_m[1], fc="#bbbbbb",
                                 ec="#555555", alpha=0.8))
        hx, hy = mission.home.position_m[:2]  # type: ignore[attr-defined]
        ax.plot(hx, hy, "ks")
        ax.annotate("S", (hx, hy), textcoords="offset points", xytext=(6, 6))
        d = mission.dropoff  # type: ignore[attr-defined]
        ax.add_patch(Circle(d.center_m, d.radius_m, fc="none", ec="r", ls="--"))
        ax.annotate("D", d.center_m, textcoords="offset points", xytext=(6, 6), color="r")
        px, py = mission.payload.position_m[:2]  # type: ignore[attr-defined]
        ax.plot(px, py, "x", color=_GREEN, label="payload estimate (mission)")
    ax.plot(sig["x_m"], sig["y_m"], color=_TEAL, lw=1.5, label="UAV path")
    if np.isfinite(sig["payload_x_m"]).any():
        ax.plot(sig["payload_x_m"], sig["payload_y_m"], color=_GREEN, lw=2.5, label="payload path")
    if np.isfinite(sig["det_x_m"]).any():
        ax.plot(sig["det_x_m"], sig["det_y_m"], ".", ms=2, color="#8fd18f", label="camera estimate")
    ax.set_aspect("equal")
    ax.set_xlabel("x (east) [m]")
    ax.set_ylabel("y (north) [m]")
    ax.set_title("Path with the obstacles known to the MPC (cf. Fig. 10c)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _velocities(sig: dict[str, np.ndarray], spans: list, out: Path) -> None:
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    t = sig["t_s"]
    names = (("vx_m_s", "cmd_vx_m_s", "v_x [m/s]"), ("vy_m_s", "cmd_vy_m_s", "v_y [m/s]"),
             ("vz_m_s", "cmd_vz_m_s", "v_z [m/s]"), ("yaw_rate_rad_s", "cmd_yaw_rate_rad_s", "yaw rate [rad/s]"))
    for i, (ax, (act, cmd, label)) in enumerate(zip(axes, names, strict=True)):
        _shade_phases(ax, spans, label=i == 0)
        ax.plot(t, sig[cmd], "--", color="C1", lw=1, label="commanded")
        ax.plot(t, sig[act], color="C0", lw=1, label="actual")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("vehicle time [s]")
    fig.suptitle("Commanded vs actual velocities, world ENU (cf. Fig. 11)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _force(sig: dict[str, np.ndarray], spans: list, out: Path) -> None:
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t = sig["t_s"]
    _shade_phases(ax1, spans, label=True)
    ax1.plot(t, sig["f_m_n"], color="C0", lw=1, label="f_m (load cell)")
    ax1.plot(t, sig["f_ref_n"], "--", color="C3", lw=1, label="nominal force")
    ax1.set_ylabel("force [N]")
    ax1.grid(alpha=0.3)
    ax1.legend(loc="upper right", fontsize=8)
    _shade_phases(ax2, spans, label=False)
    ax2.plot(t, sig["beta"], color="C2", label="beta (1 fluidized, 0 jammed)")
    ax2.plot(t, sig["zeta"], color="C4", lw=1, label="zeta (1 force mode)")
    ax2.set_ylim(-0.05, 1.1)
    ax2.set_xlabel("vehicle time [s]")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper right", fontsize=8)
    fig.suptitle("Contact force, gripper state and control mode (cf. Fig. 12)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _position(sig: dict[str, np.ndarray], spans: list, out: Path) -> None:
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t = sig["t_s"]
    _shade_phases(ax1, spans, label=True)
    ax1.plot(t, sig["x_m"], label="x")
    ax1.plot(t, sig["y_m"], label="y")
    ax1.plot(t, sig["ref_x_m"], ":", color="C0", lw=1, label="x ref (carrot)")
    ax1.plot(t, sig["ref_y_m"], ":", color="C1", lw=1, label="y ref (carrot)")
    ax1.set_ylabel("position [m]")
    ax1b = ax1.twinx()
    ax1b.plot(t, sig["yaw_rad"], color="C2", lw=1, label="yaw")
    ax1b.set_ylabel("yaw [rad]")
    ax1.legend(loc="upper left", fontsize=8)
    ax1.grid(alpha=0.3)
    _shade_phases(ax2, spans, label=False)
    ax2.plot(t, sig["z_m"], color="C0", label="altitude")
    ax2.plot(t, sig["ref_z_m"], ":", color="C3", lw=1, label="altitude ref")
    ax2.set_ylabel("z [m]")
    ax2.set_xlabel("vehicle time [s]")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper right", fontsize=8)
    fig.suptitle("xy position and yaw (top), altitude (bottom) (cf. Fig. 13)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def draw_all(log_dir: Path) -> list[Path]:
    """Draw the four figures into log_dir. Returns the files written.

    Raises:
        FileNotFoundError: log_dir has no signals.csv.
    """
    log_dir = Path(log_dir)
    sig_path = log_dir / "signals.csv"
    if not sig_path.is_file():
        msg = f"{log_dir}: no signals.csv (not a flight log directory)"
        raise FileNotFoundError(msg)
    sig = read_signals(sig_path)
    mission = None
    if (log_dir / "mission.yaml").is_file():
        from gcs.mission.schema import load_mission

        mission = load_mission(log_dir / "mission.yaml")
    spans = _phase_spans(sig["t_s"], sig["phase"])
    files = [log_dir / n for n in PLOT_FILES]
    _path(sig, mission, files[0])
    _velocities(sig, spans, files[1])
    _force(sig, spans, files[2])
    _position(sig, spans, files[3])
    return files


# the columns the four figures draw; a signals.csv without them is not an aerograsp flight log
_PLOTTED = ("t_s", "phase", "x_m", "y_m", "z_m", "yaw_rad", "ref_x_m", "ref_y_m", "ref_z_m", "f_m_n", "f_ref_n",
            "beta", "zeta")


def log_problem(log_dir: Path) -> str | None:
    """Why `log_dir` cannot be plotted (missing, empty, foreign, no samples), or None when it can."""
    if not log_dir.is_dir():
        return f"{log_dir}: no such directory"
    sig_path = log_dir / "signals.csv"
    if not sig_path.is_file():
        found = "it is empty" if not any(log_dir.iterdir()) else "it has no signals.csv"
        return f"{log_dir}: not a flight log ({found}; `aerograsp run --log-dir DIR` writes one)"
    with sig_path.open(encoding="utf-8", errors="replace", newline="") as fh:
        header = next(csv.reader(fh), [])
        has_row = any(line.strip() for line in fh)
    missing = [c for c in _PLOTTED if c not in header]
    if missing:
        return f"{sig_path}: not an aerograsp signal table (no column {', '.join(missing)})"
    if not has_row:
        return f"{sig_path}: no samples (the flight ended before the first planner tick)"
    return None


def main(args: argparse.Namespace) -> int:
    """`aerograsp plot LOG_DIR`: 0 when drawn; 2 when LOG_DIR is missing, empty, foreign or unreadable."""
    log_dir = Path(args.log_dir)
    problem = log_problem(log_dir)
    files: list[Path] = []
    if problem is None:
        try:
            files = draw_all(log_dir)
        except ValueError as exc:  # a damaged table, or a mission copy that no longer loads (MissionFileError)
            problem = f"{log_dir}: cannot read the log ({exc})"
    if problem is not None:
        print(f"aerograsp plot: {problem}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    for f in files:
        print(f)
    return ExitCode.OK
