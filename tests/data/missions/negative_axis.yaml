version: 1
name: negative_axis
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06]}
dropoff: {center_m: [0.0, 4.0]}
obstacles:
  - {center_m: [2.0, -3.0], semi_axes_m: [1.0, 0.5]}
  - {center_m: [2.0, -6.0], semi_axes_m: [1.0, 0.5]}
  - {center_m: [6.0, -3.0], semi_axes_m: [1.0, 0.5]}
  - {center_m: [9.0, 3.0], semi_axes_m: [-1.0, 0.5]}
