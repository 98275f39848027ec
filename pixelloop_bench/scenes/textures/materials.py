"""Material names and their groupings by surface (floor, wall, ceiling, furniture).

The names live apart from the generator registry (``make.py``) so that ``random_palette`` can
validate them without a circular import; ``make.py`` checks that both list the same materials.
"""

from __future__ import annotations

MATERIALS: tuple[str, ...] = (
    "wood_planks",
    "tiles",
    "carpet",
    "concrete",
    "plaster",
    "wallpaper",
    "brick",
    "panels",
    "ceiling",
    "wood",
    "fabric",
    "metal",
    "laminate",
)
FLOOR_MATERIALS: tuple[str, ...] = ("wood_planks", "tiles", "carpet", "concrete")
WALL_MATERIALS: tuple[str, ...] = ("plaster", "wallpaper", "brick", "panels")
CEILING_MATERIALS: tuple[str, ...] = ("ceiling",)
FURNITURE_MATERIALS: tuple[str, ...] = ("wood", "fabric", "metal", "laminate")

_KNOWN = frozenset(MATERIALS)  # hashed lookup, like the generator mapping it stands in for


def check_material(material: str) -> None:
    """Raise ValueError for an unknown material name."""
    if material not in _KNOWN:
        raise ValueError(f"material must be one of {MATERIALS}, got {material!r}")
