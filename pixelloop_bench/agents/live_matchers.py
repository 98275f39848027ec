"""The live image as the map agents match it: its matchers, built from the map's matcher kind
and the agent's `live_matcher` settings once per scene (kept in `navmap.shared`), and its
`View` (with the true pose and rendered depth only for a ground-truth matcher)."""

from __future__ import annotations

from dataclasses import fields


def matcher_settings(navmap) -> set[str]:
    """Setting names of the map's matcher kind (to know, e.g., whether it can densify)."""
    from pixelloop_bench.perception.registry import get_matcher

    params = getattr(get_matcher(navmap.matcher_name), "params", None)
    try:
        return {f.name for f in fields(params)}
    except TypeError:
        return set()


def live_matchers(navmap, settings: dict) -> tuple[object, object]:
    """(sparse, dense) two-stage matchers: candidates are verified with sparse matches, the
    chosen reference may be matched again with densification (when the kind has it). Only
    the settings the map's matcher kind has apply (e.g. the classical `max_features`)."""
    from pixelloop_bench.perception.registry import get_matcher
    from pixelloop_bench.perception.stages import two_stage

    known = matcher_settings(navmap)
    params = {k: v for k, v in settings.items() if k in known}
    sparse = {**params, "densify": False} if "densify" in known else params
    out = []
    for name, p in (("sparse", sparse), ("dense", params)):
        key = f"live-matcher/{navmap.matcher_name}/{name}/{sorted(p.items())}"
        if key not in navmap.shared:
            navmap.shared[key] = two_stage(get_matcher(navmap.matcher_name, **p))
        out.append(navmap.shared[key])
    return out[0], out[1]


def check_ground_truth_inputs(navmap, context) -> None:
    """A ground-truth matcher needs the live camera pose and rendered depth."""
    privileged = context.privileged
    if navmap.ground_truth and (privileged is None or privileged.camera_pose is None):
        raise ValueError(
            f"matcher {navmap.matcher_name!r} uses ground truth: it needs the live camera "
            "pose and rendered depth (context.privileged)"
        )


def live_view(rgb, depth, navmap, context):
    """The live image as the matcher sees it; with a ground-truth matcher (an upper bound,
    named in every table) also its true pose and rendered depth."""
    from pixelloop_bench.perception.types import View

    pose = gt_depth = None
    if navmap.ground_truth:
        pose, gt_depth = context.privileged.camera_pose(), context.privileged.rendered_depth()
    return View(rgb, depth, context.intrinsics, "live", pose, gt_depth)
