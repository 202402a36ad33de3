"""The aerograsp jamming-gripper MAVLink dialect.

``jamming_gripper.xml`` includes ``common.xml``; ``jamming_gripper.py`` is the module
pymavlink's mavgen generates from it (MAVLink 2, Python 3) and is committed. Regenerate
with ``python -m mavlink_dialect.generate``. `codec` is the sans-IO MAVLink 2 codec both ends use
(sequence numbers, signing, counting bad frames), with two fast paths for unsigned MAVLink 2:
`fast_decode` (beside pymavlink's parser) and `fast_encode` (installed over the generated ``_pack``).
"""

from mavlink_dialect import jamming_gripper as dialect

__all__ = ["dialect"]
