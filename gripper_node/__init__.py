"""The vehicle-side jamming-gripper node: the gripper as its own MAVLink component beside any autopilot.

Sans-IO core: `node` (GripperNode: commands in, status and acks out, the safety rules), `hardware`
(what a backend is), `mcu` (the line protocol to the microcontroller), `virtual` (the UG model and a
load cell on the vehicle's telemetry). Thin IO: `runner` (asyncio over aerocommon.transport), `cli`.
Imports aerocommon, mavlink_dialect and the simulator's sans-IO UG model only; neither gcs nor
hil_sim imports it.
"""
