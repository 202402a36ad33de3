# Issue 11 (tight spaces): the payload stands between two pillars whose ellipses, inflated by the
# body radius r_B = 0.35 m, leave a 0.2 m free corridor (0.5 m of air between each solid and the payload).
version: 1
name: tight_two_pillars
home: {position_m: [0.0, 0.0, 0.0], yaw_rad: 0.0}
payload:
  position_m: [3.05, 0.05, 0.08]  # the operator's estimate, 7 cm off the truth
  uncertainty_m: 0.2
  size_m: [0.06, 0.08]
  mass_kg: 0.2
dropoff: {center_m: [-1.0, 2.0], radius_m: 0.5}
obstacles:  # semi-axes 0.3 m (solid radius 0.25 m); inflated 0.65 m; centres 1.5 m apart: 0.2 m between
  - {name: pillar_left, center_m: [3.0, 0.75], semi_axes_m: [0.3, 0.3]}
  - {name: pillar_right, center_m: [3.0, -0.75], semi_axes_m: [0.3, 0.3]}
flight: {takeoff_altitude_m: 1.2, safety_altitude_m: 0.8, cruise_altitude_m: 1.2, cruise_speed_m_s: 0.6}
timeouts: {search_s: 8.0, approach_s: 120.0}
camera: {width_px: 424, height_px: 240, rate_hz: 10.0}
sim:
  world:
    obstacles:
      - {shape: cylinder, name: pillar_left, position_m: [3.0, 0.75, 1.3], radius_m: 0.25, height_m: 2.6}
      - {shape: cylinder, name: pillar_right, position_m: [3.0, -0.75, 1.3], radius_m: 0.25, height_m: 2.6}
  payload: {position_m: [3.0, 0.0, 0.0], diameter_m: 0.06, height_m: 0.08, mass_kg: 0.2}
  dropoff: {position_m: [-1.0, 2.0, 0.0], radius_m: 0.5}
  vehicle: {start_position_m: [0.0, 0.0, 0.0], start_yaw_rad: 0.0}
