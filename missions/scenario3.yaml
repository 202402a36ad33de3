# Paper scenario 3 (grasping approach), in mission form: start (2, 0, 2) m with yaw -90 deg, the
# payload at (-1.5, 0, 0) m; the vehicle keeps the safety altitude until it is above the payload,
# then descends through the funnel (24)-(27) and grasps. Drop-off back near the start.
version: 1
name: scenario3
description: "Paper scenario 3 as a pick-and-place: start (2, 0) m, take-off to 2 m, payload at (-1.5, 0)."
home:
  position_m: [2.0, 0.0, 0.0]
  yaw_rad: -1.570796
payload:
  position_m: [-1.5, 0.0, 0.06]
  uncertainty_m: 0.2
  size_m: [0.06, 0.06]
dropoff:
  center_m: [1.0, -1.5]
  radius_m: 0.5
flight:
  takeoff_altitude_m: 2.0
  safety_altitude_m: 0.5
  cruise_altitude_m: 2.0
  cruise_speed_m_s: 0.5
sim:
  payload:
    position_m: [-1.5, 0.0, 0.0]
    diameter_m: 0.06
    height_m: 0.06
  dropoff:
    position_m: [1.0, -1.5, 0.0]
  vehicle:
    start_position_m: [2.0, 0.0, 0.0]
    start_yaw_rad: -1.570796
