name: no_version
home: {position_m: [0.0, 0.0, 0.0]}
