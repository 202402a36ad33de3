version: 1
name: unknown_key
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06], colour: green}
dropoff: {center_m: [0.0, 4.0]}
