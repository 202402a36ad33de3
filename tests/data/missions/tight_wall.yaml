# Issue 11 (tight spaces): the payload stands 0.5 m from a 4 m wall (the wall's face at y = -0.5).
# The wall's ellipse reaches 0.4 m from the payload; inflated by r_B = 0.35 m, 0.05 m.
version: 1
name: tight_wall
home: {position_m: [0.0, 0.0, 0.0], yaw_rad: 0.0}
payload:
  position_m: [3.05, 0.05, 0.08]  # the operator's estimate, 7 cm off the truth
  uncertainty_m: 0.2
  size_m: [0.06, 0.08]
  mass_kg: 0.2
dropoff: {center_m: [-1.0, 2.0], radius_m: 0.5}
obstacles:
  - {name: wall, center_m: [3.0, -0.65], semi_axes_m: [2.5, 0.25]}
flight: {takeoff_altitude_m: 1.2, safety_altitude_m: 0.8, cruise_altitude_m: 1.2, cruise_speed_m_s: 0.6}
timeouts: {search_s: 8.0, approach_s: 120.0}
camera: {width_px: 424, height_px: 240, rate_hz: 10.0}
sim:
  # ideal: the payload stands 1 cm outside the hull's reach of the wall; on `px4` the camera's fix
  # carries EKF2's few-cm bias against the mission's wall and the GCS refuses it (payload unreachable)
  realism: {preset: ideal}
  world:
    obstacles:
      - {shape: box, name: wall, position_m: [3.0, -0.65, 1.3], size_m: [4.0, 0.3, 2.6]}
  payload: {position_m: [3.0, 0.0, 0.0], diameter_m: 0.06, height_m: 0.08, mass_kg: 0.2}
  dropoff: {position_m: [-1.0, 2.0, 0.0], radius_m: 0.5}
  vehicle: {start_position_m: [0.0, 0.0, 0.0], start_yaw_rad: 0.0}
