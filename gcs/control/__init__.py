"""Low-level control shared by both modes (paper Fig. 3): the xy cascade and the `paper` low-level mode."""

from gcs.control.xy_cascade import TiltCommand, XyCascade, XyCascadeConfig

__all__ = ["TiltCommand", "XyCascade", "XyCascadeConfig"]
