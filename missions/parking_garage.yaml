# The paper's virtual experiment (Kremer et al. 2024, "Pick and place scenario", Fig. 10):
# a payload was spotted in a parking garage between a pickup truck and a pillar; its position is
# known only to +-0.5 m. The vehicle starts outside at S, enters through the entrance in the west
# wall, refines the payload position with its camera, grasps it with 2 N of activation force,
# carries it to the drop-off area D, returns to S and lands on the gripper.
# World ENU, metres, radians. The garage is an open deck (no ceiling), 16 m x 14 m, entrance 4 m.
version: 1
name: parking_garage
description: "Paper Fig. 10: pick the 200 g cylinder between the pickup truck and a pillar, drop it at D, return to S."

home:
  position_m: [-5.0, 0.0, 0.0]    # S, outside the west entrance
  yaw_rad: 0.0                    # facing the garage (east)

payload:                          # what the operator knows (truth: sim.payload)
  position_m: [10.4, -3.2, 0.08]  # estimated top centre, ~0.28 m off the truth
  uncertainty_m: 0.5
  shape: cylinder
  size_m: [0.06, 0.08]
  mass_kg: 0.2
  color: green

dropoff:
  center_m: [14.5, -3.0]          # D, east of the pickup truck
  radius_m: 0.5

route:                            # through the entrance; back around the pillar row
  approach_via_m: [[1.5, 0.0]]
  transit_via_m: []
  return_via_m: [[13.0, 0.0], [1.5, 0.0]]

flight:
  takeoff_altitude_m: 1.5
  safety_altitude_m: 1.0
  cruise_altitude_m: 1.5
  cruise_speed_m_s: 0.8

grasp:
  nominal_force_n: 2.0            # the paper's activation force

camera:                           # D435 colour stream at its 424x240 mode (the simulator renders the same)
  width_px: 424
  height_px: 240
  rate_hz: 10.0

obstacles:   # as the MPC sees them: axis-aligned ellipses (centre, semi-axes), never overflown
  - {name: wall_west_s_0, center_m: [0.0, -5.86], semi_axes_m: [0.25, 1.39]}
  - {name: wall_west_s_1, center_m: [0.0, -3.29], semi_axes_m: [0.25, 1.39]}
  - {name: wall_west_n_0, center_m: [0.0, 3.29], semi_axes_m: [0.25, 1.39]}
  - {name: wall_west_n_1, center_m: [0.0, 5.86], semi_axes_m: [0.25, 1.39]}
  - {name: wall_east_0, center_m: [16.0, -5.36], semi_axes_m: [0.25, 1.89]}
  - {name: wall_east_1, center_m: [16.0, -1.79], semi_axes_m: [0.25, 1.89]}
  - {name: wall_east_2, center_m: [16.0, 1.79], semi_axes_m: [0.25, 1.89]}
  - {name: wall_east_3, center_m: [16.0, 5.36], semi_axes_m: [0.25, 1.89]}
  - {name: wall_south_0, center_m: [2.11, -7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_south_1, center_m: [6.04, -7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_south_2, center_m: [9.96, -7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_south_3, center_m: [13.89, -7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_north_0, center_m: [2.11, 7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_north_1, center_m: [6.04, 7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_north_2, center_m: [9.96, 7.0], semi_axes_m: [2.06, 0.25]}
  - {name: wall_north_3, center_m: [13.89, 7.0], semi_axes_m: [2.06, 0.25]}
  - {name: pickup_truck_0, center_m: [9.15, -5.2], semi_axes_m: [1.55, 1.1]}
  - {name: pickup_truck_1, center_m: [11.85, -5.2], semi_axes_m: [1.55, 1.1]}
  - {name: pickup_truck_mid, center_m: [10.5, -5.2], semi_axes_m: [1.3, 1.15]}   # the notch between the two: 0.46 m of box uncovered
  - {name: sedan_south_0, center_m: [2.85, -5.4], semi_axes_m: [1.35, 1.05]}
  - {name: sedan_south_1, center_m: [5.15, -5.4], semi_axes_m: [1.35, 1.05]}
  - {name: sedan_south_mid, center_m: [4.0, -5.4], semi_axes_m: [1.2, 1.1]}
  - {name: sedan_north_0, center_m: [6.35, 5.4], semi_axes_m: [1.35, 1.05]}
  - {name: sedan_north_1, center_m: [8.65, 5.4], semi_axes_m: [1.35, 1.05]}
  - {name: sedan_north_mid, center_m: [7.5, 5.4], semi_axes_m: [1.2, 1.1]}
  - {name: pillar_sw, center_m: [5.5, -3.6], semi_axes_m: [0.3, 0.3]}
  - {name: pillar_nw, center_m: [5.5, 3.6], semi_axes_m: [0.3, 0.3]}
  - {name: pillar_ne, center_m: [11.0, 3.6], semi_axes_m: [0.3, 0.3]}
  - {name: pillar_se, center_m: [11.0, -2.4], semi_axes_m: [0.3, 0.3]}

sim:                              # the simulator's ground truth (ignored with --connect)
  world:
    obstacles:
      - {shape: box, name: wall_west_s, position_m: [0.0, -4.58, 1.3], size_m: [0.3, 5.15, 2.6], color_rgba: [0.75, 0.75, 0.72, 1.0]}
      - {shape: box, name: wall_west_n, position_m: [0.0, 4.58, 1.3], size_m: [0.3, 5.15, 2.6], color_rgba: [0.75, 0.75, 0.72, 1.0]}
      - {shape: box, name: wall_east, position_m: [16.0, 0.0, 1.3], size_m: [0.3, 14.3, 2.6], color_rgba: [0.75, 0.75, 0.72, 1.0]}
      - {shape: box, name: wall_south, position_m: [8.0, -7.0, 1.3], size_m: [15.7, 0.3, 2.6], color_rgba: [0.75, 0.75, 0.72, 1.0]}
      - {shape: box, name: wall_north, position_m: [8.0, 7.0, 1.3], size_m: [15.7, 0.3, 2.6], color_rgba: [0.75, 0.75, 0.72, 1.0]}
      - {shape: box, name: pickup_truck, position_m: [10.5, -5.2, 0.95], size_m: [5.4, 2.0, 1.9], color_rgba: [0.15, 0.25, 0.6, 1.0]}
      - {shape: box, name: sedan_south, position_m: [4.0, -5.4, 0.75], size_m: [4.6, 1.9, 1.5], color_rgba: [0.6, 0.1, 0.1, 1.0]}
      - {shape: box, name: sedan_north, position_m: [7.5, 5.4, 0.75], size_m: [4.6, 1.9, 1.5], color_rgba: [0.85, 0.85, 0.85, 1.0]}
      - {shape: cylinder, name: pillar_sw, position_m: [5.5, -3.6, 1.3], radius_m: 0.25, height_m: 2.6, color_rgba: [0.7, 0.7, 0.65, 1.0]}
      - {shape: cylinder, name: pillar_nw, position_m: [5.5, 3.6, 1.3], radius_m: 0.25, height_m: 2.6, color_rgba: [0.7, 0.7, 0.65, 1.0]}
      - {shape: cylinder, name: pillar_ne, position_m: [11.0, 3.6, 1.3], radius_m: 0.25, height_m: 2.6, color_rgba: [0.7, 0.7, 0.65, 1.0]}
      - {shape: cylinder, name: pillar_se, position_m: [11.0, -2.4, 1.3], radius_m: 0.25, height_m: 2.6, color_rgba: [0.7, 0.7, 0.65, 1.0]}
  payload:
    position_m: [10.2, -3.4, 0.0]  # true bottom centre
    diameter_m: 0.06
    height_m: 0.08
    mass_kg: 0.2
  dropoff:
    position_m: [14.5, -3.0, 0.0]
    radius_m: 0.5
  vehicle:
    start_position_m: [-5.0, 0.0, 0.0]
    start_yaw_rad: 0.0
