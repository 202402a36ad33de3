# the payload sits inside a ring of overlapping ellipses
version: 1
name: unreachable
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [8.0, 0.0, 0.06]}
dropoff: {center_m: [0.0, 4.0]}
obstacles:
  - {center_m: [8.0, 2.0], semi_axes_m: [2.5, 0.5]}
  - {center_m: [8.0, -2.0], semi_axes_m: [2.5, 0.5]}
  - {center_m: [6.0, 0.0], semi_axes_m: [0.5, 2.5]}
  - {center_m: [10.0, 0.0], semi_axes_m: [0.5, 2.5]}
