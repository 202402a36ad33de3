"""The other units' config models that a mission composes.

Each name is the owning unit's pydantic model when that unit is installed, so the mission file is
checked by the same rules as the component. (During development a unit may be absent; its section
is then accepted as a plain mapping and checked when the component is built.)
"""

from __future__ import annotations

from typing import Any

__all__ = ["MpcConfig", "ForceControlConfig", "CameraConfig", "BlobConfig", "SimConfig"]

MpcConfig: Any
ForceControlConfig: Any
CameraConfig: Any
BlobConfig: Any
SimConfig: Any

try:
    from gcs.mpc import MpcConfig
except ImportError:  # pragma: no cover - unit not landed
    MpcConfig = dict[str, Any]
try:
    from gcs.force import ForceControlConfig
except ImportError:  # pragma: no cover
    ForceControlConfig = dict[str, Any]
try:
    from gcs.perception import BlobConfig, CameraConfig
except ImportError:  # pragma: no cover
    CameraConfig = dict[str, Any]
    BlobConfig = dict[str, Any]
try:
    from hil_sim.config import SimConfig
except ImportError:  # pragma: no cover
    SimConfig = dict[str, Any]
