"""The controller's own signals, one CSV row per planner tick (`signals.csv` in the log directory).

Columns are fixed (`COLUMNS`) so plots and tests can rely on them; a value that does not apply in a
tick (e.g. the MPC cost in force mode) is written as an empty cell and read back as NaN. World ENU,
SI units, vehicle time. The file is flushed every `flush_every` rows and on close, so an interrupted
run still leaves a readable table.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["COLUMNS", "SignalWriter", "read_signals"]

COLUMNS: tuple[str, ...] = (
    "t_s", "phase", "zeta", "c_lock",
    "x_m", "y_m", "z_m", "yaw_rad", "vx_m_s", "vy_m_s", "vz_m_s", "yaw_rate_rad_s",
    "ref_x_m", "ref_y_m", "ref_z_m", "ref_yaw_rad",
    "vis_x_m", "vis_y_m", "vis_z_m",
    "cmd_vx_m_s", "cmd_vy_m_s", "cmd_vz_m_s", "cmd_yaw_rate_rad_s",
    "mpc_cost", "mpc_solve_ms", "mpc_iterations", "mpc_status",
    "f_m_n", "f_ref_n", "e_f_n", "u_t_n", "beta", "gripper_state", "payload_attached", "mass_est_kg",
    "det_x_m", "det_y_m", "det_z_m",
    "payload_x_m", "payload_y_m", "payload_z_m",
    "true_x_m", "true_y_m", "true_z_m",  # the vehicle's simulator truth (judging only; blank on a vehicle)
)
_TEXT = {"phase", "mpc_status", "gripper_state"}
_COLUMN_SET = frozenset(COLUMNS)


def _cell(v: Any) -> str:
    if type(v) is float:  # most cells: the same text as below, without the isinstance chain (issue 16)
        return f"{v:.6g}" if math.isfinite(v) else ""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(v) else f"{float(v):.6g}"
    return str(v)


class SignalWriter:
    """Append-only CSV writer with the fixed column set."""

    def __init__(self, path: Path, flush_every: int = 50) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] | None = self.path.open("w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._fh)
        self._csv.writerow(COLUMNS)
        self._flush_every = flush_every
        self.rows = 0

    def write(self, row: Mapping[str, Any]) -> None:
        """Write one tick. Unknown keys raise (a typo would silently lose a signal)."""
        unknown = row.keys() - _COLUMN_SET
        if unknown:
            msg = f"signal table: unknown column(s) {sorted(unknown)}"
            raise KeyError(msg)
        if self._fh is None:
            msg = f"signal table {self.path} is closed"
            raise ValueError(msg)
        self._csv.writerow([_cell(row.get(c)) for c in COLUMNS])
        self.rows += 1
        if self.rows % self._flush_every == 0:
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> SignalWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_signals(path: Path) -> dict[str, np.ndarray]:
    """Read `signals.csv` into column arrays (floats, NaN for empty; text columns as str arrays)."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [r for r in reader if len(r) == len(header)]
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        col = [r[i] for r in rows]
        if name in _TEXT:
            out[name] = np.array(col, dtype=str)
        else:
            out[name] = np.array([float(v) if v != "" else np.nan for v in col], dtype=float)
    return out
