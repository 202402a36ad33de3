version: 1
name: missing_dropoff
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06]}
