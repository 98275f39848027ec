"""The top-down navigation grid: which floor cells the agent's centre may occupy, their
islands, world <-> cell conversion, and saving. `navgrid_build` makes one from a mesh.

Cells are centred on the lattice ``cell_size * Z^2`` (the grid origin is offset by half a cell),
so geometry at round coordinates sits on cell centres rather than on cell boundaries.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from pixelloop_bench.sim.raster import supercover_cells


@dataclass(frozen=True)
class NavGridConfig:
    """Parameters of the navigation grid (metres)."""

    cell_size: float = 0.05
    agent_height: float = 1.5
    agent_radius: float = 0.1
    floor_tolerance: float = 0.05
    ground_height: float | None = None
    min_island_area: float = 0.25

    def __post_init__(self) -> None:
        for name in ("cell_size", "agent_height", "floor_tolerance"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise ValueError(
                    f"NavGridConfig.{name} must be a positive finite number, got {value!r}"
                )
        for name in ("agent_radius", "min_island_area"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value < 0:
                raise ValueError(
                    f"NavGridConfig.{name} must be a non-negative finite number, got {value!r}"
                )
        if self.agent_height <= self.floor_tolerance:
            raise ValueError(
                f"NavGridConfig.agent_height ({self.agent_height}) must exceed "
                f"floor_tolerance ({self.floor_tolerance})"
            )
        gh = self.ground_height
        if gh is not None and (not _is_real(gh) or not math.isfinite(gh)):
            raise ValueError(f"NavGridConfig.ground_height must be None or finite, got {gh!r}")


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


DEFAULT_CONFIG = NavGridConfig()


@dataclass(frozen=True, eq=False)
class NavGrid:
    """Boolean top-down navigability grid with island labels.

    ``navigable[r, c]`` covers the square of side ``cell_size`` centred at
    ``(origin[0] + (c + .5) * cell_size, origin[1] + (r + .5) * cell_size)``.  Arrays are stored
    read-only so that caches built on top of a grid stay valid.
    """

    navigable: np.ndarray
    islands: np.ndarray
    origin: tuple[float, float]
    cell_size: float
    ground_z: float
    config: NavGridConfig
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        nav = np.array(self.navigable, dtype=bool)
        isl = np.array(self.islands, dtype=np.int32)
        if nav.ndim != 2 or nav.shape != isl.shape:
            raise ValueError(
                f"navigable and islands must be 2-D with equal shapes, got {nav.shape}, {isl.shape}"
            )
        if not np.array_equal(nav, isl >= 0):
            raise ValueError("islands must be >= 0 exactly where navigable is True")
        nav.setflags(write=False)
        isl.setflags(write=False)
        object.__setattr__(self, "navigable", nav)
        object.__setattr__(self, "islands", isl)
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))
        object.__setattr__(self, "cell_size", float(self.cell_size))
        object.__setattr__(self, "ground_z", float(self.ground_z))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.navigable.shape

    @property
    def num_islands(self) -> int:
        return int(self.islands.max()) + 1 if self.navigable.any() else 0

    def world_to_cell(self, xy: np.ndarray) -> tuple:
        """Cell (row, col) containing world point(s); ints for one point, int arrays for (N, k)."""
        pts, single = as_points_xy(xy, "xy")
        g = (pts - np.asarray(self.origin)) / self.cell_size
        cols = np.floor(g[:, 0]).astype(np.intp)
        rows = np.floor(g[:, 1]).astype(np.intp)
        if single:
            return int(rows[0]), int(cols[0])
        return rows, cols

    def cell_to_world(self, rows, cols) -> np.ndarray:
        """World (x, y) of cell centres: (2,) for scalar indices, (N, 2) otherwise."""
        r = np.asarray(rows)
        c = np.asarray(cols)
        x = self.origin[0] + (c + 0.5) * self.cell_size
        y = self.origin[1] + (r + 0.5) * self.cell_size
        out = np.stack(np.broadcast_arrays(x, y), axis=-1).astype(np.float64)
        return out if out.ndim == 1 else out.reshape(-1, 2)

    def in_bounds(self, rows, cols):
        """Whether cell indices lie inside the grid (bool or bool array)."""
        r = np.asarray(rows)
        c = np.asarray(cols)
        ny, nx = self.shape
        ok = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
        return bool(ok) if ok.ndim == 0 else ok

    def contains(self, xy: np.ndarray):
        """Whether world point(s) lie on a navigable cell (bool or bool array)."""
        pts, single = as_points_xy(xy, "xy")
        rows, cols = self.world_to_cell(pts)
        ok = self.in_bounds(rows, cols)
        out = np.zeros(len(pts), dtype=bool)
        out[ok] = self.navigable[rows[ok], cols[ok]]
        return bool(out[0]) if single else out

    def clearance(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest non-navigable cell centre (cached).

        Zero on non-navigable cells.  The grid always has a non-navigable border, so the distance is
        well defined everywhere.
        """
        if "clearance" not in self._cache:
            dist = ndimage.distance_transform_edt(self.navigable) * self.cell_size
            dist.setflags(write=False)
            self._cache["clearance"] = dist
        return self._cache["clearance"]

    def area(self) -> float:
        """Navigable area in m^2."""
        return float(self.navigable.sum()) * self.cell_size**2

    def segments_navigable(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """For each segment starts[i] -> ends[i] (world xy), whether every cell it touches is
        navigable.  Conservative: grazing the corner of a blocked cell counts as touching it."""
        a, _ = as_points_xy(starts, "starts")
        b, _ = as_points_xy(ends, "ends")
        a, b = np.broadcast_arrays(a, b)
        o = np.asarray(self.origin)
        seg, rows, cols = supercover_cells((a - o) / self.cell_size, (b - o) / self.cell_size)
        ok = self.in_bounds(rows, cols)
        good = np.zeros(len(rows), dtype=bool)
        good[ok] = self.navigable[rows[ok], cols[ok]]
        n_bad = np.bincount(seg[~good], minlength=len(a))
        return n_bad == 0

    def save(self, path: str | os.PathLike) -> None:
        """Write a compressed .npz atomically (temporary file in the same folder + os.replace)."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(
                    f,
                    navigable=self.navigable,
                    islands=self.islands,
                    origin=np.asarray(self.origin, dtype=np.float64),
                    cell_size=np.float64(self.cell_size),
                    ground_z=np.float64(self.ground_z),
                    config=np.str_(json.dumps(asdict(self.config))),
                )
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike) -> NavGrid:
        """Read a grid written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            return cls(
                navigable=data["navigable"],
                islands=data["islands"],
                origin=tuple(data["origin"].tolist()),
                cell_size=float(data["cell_size"]),
                ground_z=float(data["ground_z"]),
                config=NavGridConfig(**json.loads(str(data["config"]))),
            )


def as_points_xy(p, name: str) -> tuple[np.ndarray, bool]:
    """Validate point(s) of shape (2,), (3,), (N, 2) or (N, 3); return ((N, 2) xy, is_single)."""
    arr = np.asarray(p, dtype=np.float64)
    single = arr.ndim == 1
    if single:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (2,), (3,), (N, 2) or (N, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite coordinates, got {p!r}")
    return arr[:, :2], single
