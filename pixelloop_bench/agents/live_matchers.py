"""The live image as the map agents match it: its matchers, built from the map's matcher kind
(or the kind `live_matcher: {backend: ...}` names: a diagnostic that matches the live image
differently from how the map was built) and the agent's `live_matcher` settings once per
scene (kept in `navmap.shared`), and its `View` (with the true pose and rendered depth only
for a map of a ground-truth matcher)."""

from __future__ import annotations

from dataclasses import fields


def matcher_settings(name: str) -> set[str]:
    """Setting names of a matcher kind (to know, e.g., whether it can densify): the fields of
    its params dataclass, or else its constructor's keyword arguments."""
    import inspect

    from pixelloop_bench.perception.registry import get_matcher

    matcher = get_matcher(name)
    params = getattr(matcher, "params", None)
    try:
        return {f.name for f in fields(params)}
    except TypeError:
        signature = inspect.signature(type(matcher).__init__).parameters.values()
        named = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
        return {q.name for q in signature if q.kind in named and q.name != "self"}


def live_matchers(navmap, settings: dict) -> tuple[object, object]:
    """(sparse, dense) two-stage matchers: candidates are verified with sparse matches, the
    chosen reference may be matched again with densification (when the kind has it). Only
    the settings the matcher kind has apply (e.g. the classical `max_features`); the kind is
    the map's unless `backend` names another."""
    from pixelloop_bench.perception.registry import get_matcher, matcher_uses_ground_truth
    from pixelloop_bench.perception.stages import two_stage

    name = settings.get("backend", navmap.matcher_name)
    if matcher_uses_ground_truth(name) and not navmap.ground_truth:
        raise ValueError(
            f"live_matcher backend {name!r} needs the true poses and rendered depth, which only "
            f"a map of a ground-truth matcher provides (this map's: {navmap.matcher_name!r})"
        )
    out = []
    for stage, p in live_matcher_params(name, settings).items():
        key = f"live-matcher/{name}/{stage}/{sorted(p.items())}"
        if key not in navmap.shared:
            navmap.shared[key] = two_stage(get_matcher(name, **p))
        out.append(navmap.shared[key])
    return out[0], out[1]


def live_matcher_params(name: str, settings: dict) -> dict[str, dict]:
    """The settings of the "sparse" and "dense" stages' matchers of kind `name`: those of
    `settings` the kind has, without densification for the sparse stage."""
    known = matcher_settings(name)
    params = {k: v for k, v in settings.items() if k in known}
    sparse = {**params, "densify": False} if "densify" in known else params
    return {"sparse": sparse, "dense": params}


def sparse_live_matcher(map_matcher: str, settings: dict):
    """The matcher that verifies candidates for a map of matcher kind `map_matcher` (the
    localizer's: it describes the map frames), built as `live_matchers` builds it."""
    from pixelloop_bench.perception.registry import get_matcher
    from pixelloop_bench.perception.stages import two_stage

    name = settings.get("backend", map_matcher)
    return two_stage(get_matcher(name, **live_matcher_params(name, settings)["sparse"]))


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
