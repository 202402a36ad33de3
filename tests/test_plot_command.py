"""`aerograsp plot LOG_DIR`: a real flight log is drawn; an empty, foreign or damaged directory is exit 2 with the reason."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import pytest

from gcs import cli
from gcs.flightlog.plots import PLOT_FILES
from gcs.flightlog.signals import COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def _flight_log(folder: Path, rows: int) -> Path:
    """A log directory in the format `aerograsp run` writes: the garage's mission copy and `rows` signal rows."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "missions" / "parking_garage.yaml", folder / "mission.yaml")
    with (folder / "signals.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for i in range(rows):
            t = 0.01 * i
            row = {c: "" for c in COLUMNS}
            row.update(t_s=t, phase="approach" if i < rows // 2 else "contact", x_m=-5 + t, y_m=0.0,
                       z_m=1.0 + 0.1 * math.sin(t), yaw_rad=0.0, ref_x_m=-5 + t, ref_y_m=0.0, ref_z_m=1.0,
                       f_m_n=0.0 if i < rows // 2 else 2.0, f_ref_n=2.0, beta=1.0, zeta=0 if i < rows // 2 else 1)
            w.writerow([row[c] for c in COLUMNS])
    return folder


def _plot(log_dir: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    rc = cli.main(["plot", str(log_dir)])
    return rc, capsys.readouterr().err


def test_a_flight_log_is_drawn(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = _flight_log(tmp_path / "run", 200)
    rc, err = _plot(log, capsys)
    assert rc == 0, err
    assert all((log / name).stat().st_size > 1000 for name in PLOT_FILES)


@pytest.mark.parametrize("case, reason", [
    ("missing", "no such directory"),
    ("empty", "it is empty"),
    ("foreign", "it has no signals.csv"),
    ("foreign_csv", "not an aerograsp signal table (no column t_s"),
    ("no_rows", "no samples"),
    ("damaged", "cannot read the log"),
])
def test_a_directory_that_is_no_flight_log_is_exit_2_with_the_reason(case: str, reason: str, tmp_path: Path,
                                                                       capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "log"
    if case != "missing":
        log.mkdir()
    if case == "foreign":
        (log / "notes.txt").write_text("hello\n")
    elif case == "foreign_csv":
        (log / "signals.csv").write_text("time,value\n0,1\n")
    elif case == "no_rows":
        _flight_log(log, 0)
    elif case == "damaged":
        _flight_log(log, 10)
        (log / "mission.yaml").write_text("version: 1\nname: [unclosed\n")
    rc, err = _plot(log, capsys)
    assert rc == 2 and reason in err and "Traceback" not in err
    assert not any((log / name).exists() for name in PLOT_FILES) if log.exists() else True
