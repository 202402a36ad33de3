# a minimal valid mission the broken ones are derived from
version: 1
name: minimal
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06]}
dropoff: {center_m: [0.0, 4.0]}
obstacles:
  - {name: box_a, center_m: [2.0, -3.0], semi_axes_m: [1.0, 0.5]}
