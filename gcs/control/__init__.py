"""Low-level control (paper Fig. 3), sans-IO: the xy position/velocity cascade both modes share.

`gcs.planner.low_level` flies it together with the sliding-mode altitude law (40) of `gcs.force`
(force mode, and trajectory mode under `control.low_level: paper`).
"""

from gcs.control.xy_cascade import TiltCommand, XyCascade, XyCascadeConfig

__all__ = ["TiltCommand", "XyCascade", "XyCascadeConfig"]
