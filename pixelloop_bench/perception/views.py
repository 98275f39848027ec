"""Views of map frames as perception sees them: RGB, the chosen sensor-depth model and, only
when a ground-truth backend asks for it, the pose and rendered depth."""

from __future__ import annotations

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.perception.types import DepthModel, View


def map_view(run: MapRun, i: int, depth_model: DepthModel, ground_truth: bool = False) -> View:
    """Frame i of a mapping run; `ground_truth` adds its pose and rendered depth."""
    gt_depth = run.depth(i)
    frame_id = f"{run.key}/{i}"
    return View(
        rgb=run.rgb(i),
        depth=depth_model(gt_depth, frame_id),
        intrinsics=run.intrinsics,
        frame_id=frame_id,
        pose=run.poses[i] if ground_truth else None,
        gt_depth=gt_depth if ground_truth else None,
    )
