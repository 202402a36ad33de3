# A short pick-and-place for the campaign tests (one flight ~15 s wall in lockstep): payload 3 m away.
version: 1
name: campaign_short
home: {position_m: [0.0, 0.0, 0.0], yaw_rad: 0.0}
payload:
  position_m: [2.8, 1.2, 0.08]
  uncertainty_m: 0.5
  size_m: [0.06, 0.08]
  mass_kg: 0.2
dropoff: {center_m: [-1.0, 2.0], radius_m: 0.5}
obstacles:
  - {name: crate, center_m: [1.5, -2.5], semi_axes_m: [0.6, 0.4]}
flight: {takeoff_altitude_m: 1.2, safety_altitude_m: 0.8, cruise_altitude_m: 1.2, cruise_speed_m_s: 0.8}
timeouts: {search_s: 8.0}
camera: {width_px: 424, height_px: 240, rate_hz: 10.0}
sim:
  world:
    obstacles:
      - {shape: box, name: crate, position_m: [1.5, -2.5, 0.5], size_m: [1.0, 0.6, 1.0]}
  payload: {position_m: [2.6, 1.0, 0.0], diameter_m: 0.06, height_m: 0.08, mass_kg: 0.2}
  dropoff: {position_m: [-1.0, 2.0, 0.0], radius_m: 0.5}
  vehicle: {start_position_m: [0.0, 0.0, 0.0], start_yaw_rad: 0.0}
