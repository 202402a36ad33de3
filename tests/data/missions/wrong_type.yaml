version: 1
name: wrong_type
home: {position_m: [0.0, 0.0, 0.0]}
payload: {position_m: [4.0, 0.0, 0.06]}
dropoff: {center_m: [0.0, 4.0]}
flight: {cruise_speed_m_s: fast}
