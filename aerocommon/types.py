"""Small shared type aliases: the one ``Vec3`` / ``Vec2`` every package annotates with.

They are plain tuples (immutable, hashable, what pydantic validates a 2- or 3-list into), in the
frame the name or docstring of the field says (world ENU unless stated otherwise).
"""

from __future__ import annotations

__all__ = ["Vec2", "Vec3"]

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
