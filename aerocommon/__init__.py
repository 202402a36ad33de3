"""The neutral layer below the GCS and the simulator: what both speak, importing neither.

- `frames`: the ENU/FLU <-> NED/FRD boundary (the one place that knows PX4's frames)
- `px4`: PX4's custom-mode table and MAVLink enum names
- `transport`: UDP/TCP/serial/pty byte transports and connection URLs
- `camera`: the RGB-D camera's optics/mount and the camera stream's wire format
- `constants`: gravity, PX4's Earth radius, exit codes, the camera-source grammar
- `geo`: PX4's local map projection (latitude/longitude <-> north/east on PX4's sphere)
- `safe_yaml`: YAML loading under size, depth, alias and value limits
- `types`: the shared type aliases (`Vec3`, `Vec2`)

`gcs` and `hil_sim` may import this package and `mavlink_dialect`; this package imports neither of
them (tests/test_layers.py walks the imports).
"""
