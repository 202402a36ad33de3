version: 1
name: obstacle_over_payload
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06]}
dropoff: {center_m: [0.0, 4.0]}
obstacles:
  - {name: box_a, center_m: [2.0, -3.0], semi_axes_m: [1.0, 0.5]}
  - {name: car, center_m: [4.2, 0.1], semi_axes_m: [1.0, 0.6]}
