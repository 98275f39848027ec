"""Top-down pictures of a scene: navigation grid, walls, furniture and room labels, on a
canvas that later pictures (routes, loops, trajectories) draw onto."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from pixelloop_bench.scenes.scene import Scene

BGR = tuple[int, int, int]
_OUTSIDE: BGR = (60, 60, 60)
_BLOCKED: BGR = (150, 150, 150)
_NAVIGABLE: BGR = (245, 245, 245)
_WALL: BGR = (30, 30, 30)
_FURNITURE: BGR = (90, 140, 200)
_DOOR: BGR = (60, 170, 60)


class TopDown:
    """A BGR image of a scene seen from above with a world-to-pixel transform (y up)."""

    def __init__(self, scene: Scene, pixels_per_metre: float = 40.0, margin: float = 0.5):
        grid = scene.navgrid
        self.scene = scene
        self.ppm = pixels_per_metre
        ny, nx = grid.shape
        self.x0 = grid.origin[0] - margin
        self.y0 = grid.origin[1] - margin
        self.width = int(np.ceil((nx * grid.cell_size + 2 * margin) * self.ppm))
        self.height = int(np.ceil((ny * grid.cell_size + 2 * margin) * self.ppm))
        self.image = np.full((self.height, self.width, 3), _OUTSIDE, np.uint8)

    def px(self, xy: np.ndarray) -> np.ndarray:
        """World (x, y) points (..., 2) to integer pixel coordinates (..., 2)."""
        xy = np.asarray(xy, dtype=np.float64)[..., :2]
        u = (xy[..., 0] - self.x0) * self.ppm
        v = self.height - 1 - (xy[..., 1] - self.y0) * self.ppm
        return np.round(np.stack([u, v], axis=-1)).astype(np.int32)

    def draw_grid(self) -> TopDown:
        """Navigable cells light, floor-but-blocked cells grey (cells of the nav grid)."""
        grid = self.scene.navgrid
        ny, nx = grid.shape
        cells = np.full((ny, nx, 3), _BLOCKED, np.uint8)
        cells[grid.navigable] = _NAVIGABLE
        lo = self.px(np.array([grid.origin[0], grid.origin[1] + ny * grid.cell_size]))
        hi = self.px(np.array([grid.origin[0] + nx * grid.cell_size, grid.origin[1]]))
        size = (int(hi[0] - lo[0]), int(hi[1] - lo[1]))
        scaled = cv2.resize(cells[::-1], size, interpolation=cv2.INTER_NEAREST)
        self.image[lo[1] : lo[1] + size[1], lo[0] : lo[0] + size[0]] = scaled
        return self

    def draw_furniture(self) -> TopDown:
        for body in self.scene.bodies:
            if body.get("footprint"):
                x0, y0, x1, y1 = body["footprint"]
                self.rect((x0, y0, x1, y1), _FURNITURE, filled=True)
                self.rect((x0, y0, x1, y1), _WALL, thickness=1)
        return self

    def draw_walls(self) -> TopDown:
        plan = self.scene.floorplan
        if plan is None:
            return self
        t = max(2, int(round(plan["wall_thickness"] * self.ppm)))
        for room in plan["rooms"]:
            self.rect(room["rect"], _WALL, thickness=t)
        for door in plan["doors"]:
            a, b = door["span"]
            c = door["line"]
            ends = [(a, c), (b, c)] if door["orientation"] == "x" else [(c, a), (c, b)]
            self.polyline(np.array(ends), _DOOR, thickness=t + 1)
        return self

    def draw_labels(self) -> TopDown:
        plan = self.scene.floorplan
        if plan is None:
            return self
        for room in plan["rooms"]:
            x0, y0, x1, y1 = room["interior"]
            label = f"{room['name']} {(x1 - x0) * (y1 - y0):.0f}m2"
            self.text(((x0 + x1) / 2, (y0 + y1) / 2), label, (0, 0, 160), center=True)
        return self

    def rect(self, rect: Sequence[float], color: BGR, thickness: int = 1, filled=False) -> None:
        x0, y0, x1, y1 = rect
        p0, p1 = self.px(np.array([x0, y1])), self.px(np.array([x1, y0]))
        cv2.rectangle(
            self.image, tuple(map(int, p0)), tuple(map(int, p1)), color, -1 if filled else thickness
        )

    def polyline(self, xy: np.ndarray, color: BGR, thickness: int = 2) -> None:
        pts = self.px(xy).reshape(-1, 1, 2)
        cv2.polylines(self.image, [pts], False, color, thickness, lineType=cv2.LINE_AA)

    def point(self, xy: Sequence[float], color: BGR, radius: int = 4, filled=True) -> None:
        cv2.circle(
            self.image,
            tuple(map(int, self.px(np.asarray(xy)))),
            radius,
            color,
            -1 if filled else 2,
            lineType=cv2.LINE_AA,
        )

    def text(
        self, xy: Sequence[float], label: str, color: BGR, scale: float = 0.4, center: bool = False
    ) -> None:
        u, v = self.px(np.asarray(xy))
        if center:
            (w, h), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
            u, v = u - w // 2, v + h // 2
        cv2.putText(
            self.image,
            label,
            (int(u), int(v)),
            cv2.FONT_HERSHEY_SIMPLEX,
            scale,
            color,
            1,
            cv2.LINE_AA,
        )

    def save(self, path) -> None:
        from pixelloop_bench.io import write_image

        write_image(path, self.image, bgr=True)


def scene_map(scene: Scene, pixels_per_metre: float = 40.0) -> TopDown:
    """The standard scene picture: grid, furniture, walls with doors, room labels."""
    canvas = TopDown(scene, pixels_per_metre).draw_grid().draw_furniture().draw_walls()
    canvas.draw_labels()
    canvas.text(
        (canvas.x0 + 0.1, canvas.y0 + 0.15),
        f"{scene.name}: navigable {scene.navgrid.area():.0f} m2",
        (255, 255, 255),
        scale=0.5,
    )
    return canvas
