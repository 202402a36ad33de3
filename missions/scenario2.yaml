# Paper scenario 2 (perception), in mission form: the vehicle starts with the camera pointing away from the payload (yaw 45 deg), the worst case,
# must turn to keep the payload at the origin in view, avoids the obstacle o_1 = (0, 2, 2, 1) m
# (centre (0, 2), full axes 2 x 1 m), then picks the payload up and drops it at D.
# The paper's circular reference trajectory is not a mission concept; see `aerograsp scenario 2`.
version: 1
name: scenario2
description: "Paper scenario 2 as a pick-and-place: start (2, -2, 1) m, yaw 0.785398 rad, payload at the origin."
home:
  position_m: [2.0, -2.0, 0.0]
  yaw_rad: 0.785398
payload:
  position_m: [0.0, 0.0, 0.06]
  uncertainty_m: 0.2
  size_m: [0.06, 0.06]
dropoff:
  center_m: [-2.0, -2.0]
  radius_m: 0.5
obstacles:
  - {name: o1, center_m: [0.0, 2.0], semi_axes_m: [1.0, 0.5]}
flight:
  takeoff_altitude_m: 1.0
  safety_altitude_m: 0.5
  cruise_altitude_m: 1.0
  cruise_speed_m_s: 0.5
sim:
  world:
    obstacles:
      - {shape: box, name: o1, position_m: [0.0, 2.0, 1.0], size_m: [1.4, 0.7, 2.0]}
  payload:
    position_m: [0.0, 0.0, 0.0]
    diameter_m: 0.06
    height_m: 0.06
  dropoff:
    position_m: [-2.0, -2.0, 0.0]
  vehicle:
    start_position_m: [2.0, -2.0, 0.0]
    start_yaw_rad: 0.785398
