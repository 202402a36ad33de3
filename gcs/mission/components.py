"""The other units' config models that a mission composes (one source of truth per setting).

`mpc:` is `gcs.mpc.MpcConfig` (Tables 1, 3), `force:` is `gcs.force.ForceControlConfig` (Table 2),
`camera:`/`blob:`/`tracker:` are the perception models (the simulator renders with the same camera).
`sim:` is not composed here: the mission keeps it raw and the composition root (`gcs.composition`)
validates it with the simulator's own model. The mission-level fields that overlap these models
(cruise speed = the MPC's v_max, body radius, nominal force, payload size, camera FoV/mount for the
MPC) are applied when the runner builds the components (`gcs.planner.build`), so a file states each
thing once.
"""

from __future__ import annotations

from gcs.force import ForceControlConfig
from gcs.mpc import MpcConfig
from gcs.perception import BlobConfig, CameraConfig, TrackerConfig

__all__ = ["BlobConfig", "CameraConfig", "ForceControlConfig", "MpcConfig", "TrackerConfig"]
