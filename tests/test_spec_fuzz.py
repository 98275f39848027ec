"""100 random procedural specs, seeds and layout parameters drawn in and around the
documented ranges: each loads and plans its floor and furniture (the fast path: no meshes,
textures or grid), or is refused with the file and the field named."""

from __future__ import annotations

import re

import numpy as np
import yaml

from pixelloop_bench.config import ConfigError
from pixelloop_bench.scenes.furnishing import furnish
from pixelloop_bench.scenes.layout import generate_floorplan
from pixelloop_bench.scenes.spec import load_spec

FIELD = re.compile(r"field '(layout|furniture|appearance|nav)(\.\w+)?'")


# (section, field, a value outside its documented range)
BREAKS = (
    ("layout", "footprint", [-3.0, 8.0]),
    ("layout", "min_room", 0.5),
    ("layout", "corridor_width", 6.0),
    ("layout", "min_cycles", -1),
    ("layout", "door_width", [0.3, 0.4]),
    ("furniture", "per_room", [3, 1]),
    ("furniture", "repeat_prob", 1.5),
    ("appearance", "texel_size", 0.5),
)


def random_spec(rng: np.random.Generator, k: int) -> dict:
    """Inside the documented ranges, but for one field broken in four specs out of ten."""
    lo = round(float(rng.uniform(1.8, 3.5)), 2)
    spec = {
        "name": f"fuzz_{k}",
        "split": "user",
        "seed": int(rng.integers(0, 10_000)),
        "layout": {
            "footprint": rng.uniform(4.0, 24.0, 2).round(2).tolist(),
            "corridor": str(rng.choice(["none", "straight", "L"])),
            "corridor_width": round(float(rng.uniform(0.8, 2.5)), 2),
            "min_room": lo,
            "max_room": round(lo + float(rng.uniform(0.0, 4.0)), 2),
            "min_cycles": int(rng.integers(0, 4)),
            "door_width": sorted(rng.uniform(0.7, 1.3, 2).round(2).tolist()),
        },
        "furniture": {
            "per_room": sorted(rng.integers(0, 4, 2).tolist()),
            "min_total": int(rng.integers(0, 15)),
            "repeat_prob": round(float(rng.uniform(0.0, 1.0)), 2),
        },
        "appearance": {"texel_size": round(float(rng.uniform(0.005, 0.05)), 3)},
    }
    if rng.random() < 0.4:
        section, name, value = BREAKS[int(rng.integers(len(BREAKS)))]
        spec[section][name] = value
    return spec


def test_random_specs_build_their_plans_or_are_refused_naming_the_field(tmp_path):
    rng = np.random.default_rng(2026)
    built = refused = 0
    for k in range(100):
        path = tmp_path / f"fuzz_{k}.yaml"
        path.write_text(yaml.safe_dump(random_spec(rng, k)))
        try:
            spec = load_spec(path)
        except ConfigError as exc:
            message = str(exc)
            assert message.startswith(f"{path}: field '") and "\n" not in message, message
            refused += 1
            continue
        try:
            plan = generate_floorplan(spec.layout, np.random.default_rng(spec.seed))
            fs = spec.furniture
            furnish(plan, fs.shapes, fs.per_room, fs.min_total, fs.repeat_prob, rng)
        except ValueError as exc:
            assert FIELD.search(str(exc)), f"{path}: {exc}"
            refused += 1
            continue
        assert plan.is_connected() and len(plan.rooms) >= 1
        built += 1
    assert built >= 10 and refused >= 10, (built, refused)  # both paths exercised
