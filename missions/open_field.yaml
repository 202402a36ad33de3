# Issue 25: an open field flown on a GPS-grade estimate (sim realism px4_gps: metres of estimate error).
# The payload lies 1 m from where the operator thinks it is (stated uncertainty 0.5 m): the camera does not
# see it from the stand-off at the estimate, so the GCS searches the disc the uncertainty and the
# estimator's own accuracy leave open, then grasps it, drops it at D and returns.
version: 1
name: open_field
description: "Open field on a GPS-grade estimate: the payload 1 m off its estimate is found by the search and delivered."

home:
  position_m: [0.0, 0.0, 0.0]
  yaw_rad: 0.0

payload:                          # what the operator knows (truth: sim.payload)
  position_m: [6.0, 0.0, 0.08]
  uncertainty_m: 0.5
  shape: cylinder
  size_m: [0.06, 0.08]
  mass_kg: 0.2
  color: green

dropoff:
  center_m: [2.0, 4.0]
  radius_m: 0.5

flight:
  takeoff_altitude_m: 1.5
  safety_altitude_m: 1.0
  cruise_altitude_m: 1.5
  cruise_speed_m_s: 0.8

timeouts:
  search_s: 6.0                   # look at the estimate this long, then search
  search_budget_s: 90.0

camera:
  width_px: 424
  height_px: 240
  rate_hz: 10.0

sim:
  realism: {preset: px4_gps}
  payload: {position_m: [6.8, 0.6, 0.0], diameter_m: 0.06, height_m: 0.08, mass_kg: 0.2}
  dropoff: {position_m: [2.0, 4.0, 0.0], radius_m: 0.5}
  vehicle: {start_position_m: [0.0, 0.0, 0.0], start_yaw_rad: 0.0}
