"""The aerograsp jamming-gripper MAVLink dialect.

``jamming_gripper.xml`` includes ``common.xml``; ``jamming_gripper.py`` is the module
pymavlink's mavgen generates from it (MAVLink 2, Python 3) and is committed. Regenerate
with ``python -m mavlink_dialect.generate``.
"""

from mavlink_dialect import jamming_gripper as dialect

__all__ = ["dialect"]
