"""Pictures of a scene's mapping run and episodes (like the paper's Figure 1, top): the route
coloured by sub-trajectory, revisit points, goals and their starts; and a contact sheet."""

from __future__ import annotations

import cv2
import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.mapping.route import Route, RouteConfig, revisit_events
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.viz.topdown import TopDown
from pixelloop_bench.viz.views import contact_sheet

# a qualitative palette (BGR), one colour per sub-trajectory or goal
PALETTE = [
    (75, 25, 230),
    (75, 180, 60),
    (25, 225, 255),
    (200, 130, 0),
    (48, 130, 245),
    (180, 30, 145),
    (240, 240, 70),
    (230, 50, 240),
    (60, 245, 210),
    (212, 190, 250),
    (128, 128, 0),
    (40, 110, 170),
    (0, 0, 128),
    (195, 255, 170),
    (0, 128, 128),
]


def route_of(run: MapRun) -> Route:
    """The run's route (steps, sub-trajectories, frames) rebuilt from its metadata."""
    frames = np.array([f["step"] for f in run.meta["frames"]])
    cfg = RouteConfig(**run.meta["route_config"])
    return Route(run.steps, np.array(run.meta["step_subtrajectory"]), frames, cfg)


def protocol_map(scene: Scene, run: MapRun, episodes: list[Episode]) -> TopDown:
    canvas = TopDown(scene).draw_grid().draw_furniture().draw_walls()
    route = route_of(run)
    for k in range(int(route.subtrajectory.max()) + 1):
        canvas.polyline(route.steps[route.subtrajectory == k, :2], PALETTE[k % len(PALETTE)], 2)
    states = run.states
    for ev in revisit_events(route):
        canvas.point(states[ev.frame, :2], (0, 0, 255), 4)
    goals = sorted({e.goal_frame for e in episodes})
    for g, frame in enumerate(goals):
        colour = PALETTE[(g * 4 + 2) % len(PALETTE)]
        mine = [e for e in episodes if e.goal_frame == frame]
        goal = mine[0].goal_position
        for e in mine:
            x, y, yaw = e.start_pose
            canvas.point((x, y), colour, 5)
            tip = (x + 0.35 * np.cos(yaw), y + 0.35 * np.sin(yaw))
            canvas.polyline(np.array([(x, y), tip]), (0, 0, 0), 2)
            canvas.text((x + 0.15, y + 0.15), e.id.rsplit("-", 1)[-1], (0, 0, 0))
        cx, cy = canvas.px(np.asarray(goal[:2]))
        cv2.drawMarker(canvas.image, (int(cx), int(cy)), colour, cv2.MARKER_STAR, 22, 3)
        canvas.text((goal[0] + 0.2, goal[1] - 0.3), f"goal {g}", (0, 0, 0), scale=0.5)
    stats = run.stats
    canvas.text(
        (canvas.x0 + 0.1, canvas.y0 + 0.15),
        f"{scene.name}: route {stats['length_m']:.0f} m, {len(run)} frames, "
        f"{stats['subtrajectories']} sub-trajectories, {stats['revisits']} revisits "
        "(red), starts -> goals (stars)",
        (255, 255, 255),
        scale=0.45,
    )
    return canvas


def frames_sheet(run: MapRun, count: int = 8, columns: int = 4) -> np.ndarray:
    """Evenly spaced map frames with their index written on them (RGB)."""
    images = []
    for i in np.linspace(0, len(run) - 1, count).round().astype(int):
        img = np.ascontiguousarray(run.rgb(int(i)))
        cv2.putText(
            img, f"#{i}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA
        )
        images.append(img)
    return contact_sheet(images, columns)
