# The real-time CI mission (issue 13 item 9): a short pick-and-place flown by `aerograsp run --connect`
# against `aerograsp sim` in its own process. The vehicle boots 30 m east, 20 m south of the world origin
# (home matches), so the GCS's frame anchoring is exercised whichever way the simulator reports.
version: 1
name: realtime_short
home: {position_m: [30.0, -20.0, 0.0], yaw_rad: 0.0}
payload:
  position_m: [31.6, -19.4, 0.08]
  uncertainty_m: 0.3
  size_m: [0.06, 0.08]
  mass_kg: 0.2
dropoff: {center_m: [29.2, -18.8], radius_m: 0.5}
flight: {takeoff_altitude_m: 1.0, safety_altitude_m: 0.7, cruise_altitude_m: 1.0, cruise_speed_m_s: 0.8}
timeouts: {search_s: 8.0}
camera: {width_px: 320, height_px: 180, rate_hz: 10.0}
sim:
  payload: {position_m: [31.5, -19.3, 0.0], diameter_m: 0.06, height_m: 0.08, mass_kg: 0.2}
  dropoff: {position_m: [29.2, -18.8, 0.0], radius_m: 0.5}
  vehicle: {start_position_m: [30.0, -20.0, 0.0], start_yaw_rad: 0.0}
  realism:
    frames: {boot_relative: true}  # as PX4: LOCAL_POSITION_NED from where it booted, 30 m from the world origin
    pilot: {enabled: true, rc_present: true}  # a safety pilot's RC, PX4's failsafes
    # the vehicle's parameter file, as an operator sets it up: hold on data-link or offboard loss
    params: {NAV_DLL_ACT: 1, COM_OBL_RC_ACT: 5}
