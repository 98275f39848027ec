"""Top-down pictures of episodes: the mapping route in grey, the trajectories of several
configurations on the same start and goal (like the paper's Figure 1, bottom)."""

from __future__ import annotations

import cv2
import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.viz.topdown import TopDown

COLOURS = [(60, 60, 220), (200, 120, 0), (60, 170, 60), (170, 40, 170)]  # BGR


def trajectories_picture(scene: Scene, run: MapRun, records: list[dict], goal_position) -> TopDown:
    """`records`: episode records of one episode (one per configuration)."""
    canvas = TopDown(scene).draw_grid().draw_furniture().draw_walls()
    canvas.polyline(run.states[:, :2], (170, 170, 170), 1)
    for k, rec in enumerate(records):
        traj = np.asarray(rec["trajectory"], float)
        colour = COLOURS[k % len(COLOURS)]
        canvas.polyline(traj[:, :2], colour, 2)
        canvas.point(traj[-1, :2], colour, 4)
        verdict = "success" if rec["success"] else "failure"
        canvas.text(
            (canvas.x0 + 0.1, canvas.y0 + 0.15 + 0.35 * (k + 1)),
            f"{rec['agent']} [{rec['loop_source']}]: {verdict}, {rec['steps']} steps, "
            f"p {rec['p']:.1f} m (d0 {rec['d0']:.1f} m)",
            colour,
            scale=0.45,
        )
    start = np.asarray(records[0]["trajectory"][0][:2])
    canvas.point(start, (0, 0, 0), 6)
    cx, cy = canvas.px(np.asarray(goal_position[:2]))
    cv2.drawMarker(canvas.image, (int(cx), int(cy)), (0, 140, 255), cv2.MARKER_STAR, 24, 3)
    canvas.text(
        (canvas.x0 + 0.1, canvas.y0 + 0.15),
        f"{records[0]['episode']}: start (black dot) -> goal (star); mapping route in grey; "
        f"detour ratio {records[0]['detour_ratio']:.1f}",
        (255, 255, 255),
        scale=0.45,
    )
    return canvas
