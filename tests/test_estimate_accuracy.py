"""Issue 25: preflight compares the estimate's own accuracy with the mission's obstacle margin, from the
real wire messages (ESTIMATOR_STATUS pos_horiz_accuracy, else GPS_RAW_INT h_acc)."""

from __future__ import annotations

from test_preflight_vehicle import _EST_OK, SAFE, _decoded, _facts

from gcs.autopilot import PX4
from gcs.flight.preflight import VehicleFacts, check_vehicle
from mavlink_dialect.codec import dialect

MAV = dialect.MAVLink(None, srcSystem=1, srcComponent=1)


def _with_accuracy(acc_m: float) -> VehicleFacts:
    f = _facts(est_flags=None)
    f.handle(_decoded(MAV.estimator_status_encode(0, _EST_OK, 0, 0, 0, 0, 0, 0, acc_m, 0.1)))
    return f


def test_that_a_gps_grade_estimate_is_refused_near_obstacles_naming_both_numbers() -> None:
    problems, lines = check_vehicle(_with_accuracy(1.5), SAFE, PX4, obstacle_margin_m=0.15)
    assert any("horizontal accuracy 1.50 m (ESTIMATOR_STATUS pos_horiz_accuracy, 1 sigma; 95 %: 3.00 m)" in p
               and "obstacle margin 0.15 m" in p for p in problems)
    assert "estimate accuracy: 1.50 m horizontal, 1 sigma (ESTIMATOR_STATUS pos_horiz_accuracy)" in lines


def test_that_an_rtk_grade_estimate_passes_and_open_fields_do_not_care() -> None:
    problems, _ = check_vehicle(_with_accuracy(0.04), SAFE, PX4, obstacle_margin_m=0.15)
    assert problems == []
    problems, _ = check_vehicle(_with_accuracy(1.5), SAFE, PX4, obstacle_margin_m=None)  # no obstacles
    assert problems == []


def test_that_the_gps_receiver_s_accuracy_is_the_fallback_and_unknown_is_said() -> None:
    f = _facts()
    gps = MAV.gps_raw_int_encode(0, 3, 0, 0, 0, 80, 120, 0, 65535, 12, 0, 900, 1500, 0, 0)  # h_acc 0.9 m
    f.handle(_decoded(gps))
    problems, lines = check_vehicle(f, SAFE, PX4, obstacle_margin_m=0.5)
    assert any("0.90 m (GPS_RAW_INT h_acc" in p for p in problems)
    _, lines = check_vehicle(_facts(), SAFE, PX4, obstacle_margin_m=0.5)
    assert any(line.startswith("estimate accuracy: unknown") for line in lines)
