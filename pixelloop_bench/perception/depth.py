"""Sensor-depth models: what a robot's depth camera reports, given the rendered depth.

`GTDepth` passes the rendered depth through. `NoisyDepth` imitates an active-stereo RealSense
D435-class camera: axial noise whose standard deviation grows with the square of the depth
(stereo disparity error is roughly constant, and depth is inversely proportional to disparity),
no returns closer than the minimum range or farther than the usable range, holes along depth
discontinuities (stereo cannot match there: one camera sees what the other cannot), and a few
random holes. Noise is seeded from (seed, frame id) through a stable hash, so a frame gets the
same depth in every run and every process.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pixelloop_bench.perception.registry import get_depth_model
from pixelloop_bench.perception.types import DepthModel


class GTDepth:
    """The rendered depth, unchanged (a perfect depth sensor)."""

    name = "gt"

    def __call__(self, gt_depth: np.ndarray, frame_id: str) -> np.ndarray:
        return np.array(gt_depth, dtype=np.float32, copy=True)

    def __repr__(self) -> str:
        return "GTDepth()"


@dataclass(frozen=True)
class NoisyDepthParams:
    """Parameters of `NoisyDepth`; defaults are a D435 at 1-2 m..8 m indoors.

    sigma(z) = sigma_base + sigma_quadratic * z^2 metres: 1 mm + 2.5 mm/m^2 gives 3.5 mm at 1 m,
    11 mm at 2 m, 41 mm at 4 m and 16 cm at 8 m (0.35 %, 0.55 %, 1 % and 2 % of the depth), in
    line with the D435's specified < 2 % RMS error at 2 m (typically well under) and its
    quadratic growth from a subpixel disparity error of about 0.08 px. An edge is a jump of
    more than 10 % to a 4-neighbour: door frames and furniture outlines, but not a floor seen at
    a grazing angle (its depth changes by 1/(v - cy) per row, > 10 % only beyond ~7 m at
    160x120). Both sides of an edge drop out, and pixels within `edge_dilation` of it do with
    probability `edge_dilation_prob`: a ragged band 2-4 px wide, like a D435's holes at
    occlusion boundaries.
    """

    sigma_base: float = 0.001  # metres
    sigma_quadratic: float = 0.0025  # metres per square metre of depth
    min_range: float = 0.2  # metres; nearer is invalid (the D435's minimum depth)
    max_range: float = 8.0  # metres; farther is invalid (too little disparity left)
    edge_threshold: float = 0.1  # relative depth jump to a neighbour that makes an edge
    edge_dilation: int = 1  # pixels around an edge that may also drop out
    edge_dilation_prob: float = 0.5  # probability that such a pixel drops out
    speckle_prob: float = 0.002  # probability of a random hole at any pixel
    seed: int = 0

    def __post_init__(self) -> None:
        if self.sigma_base < 0 or self.sigma_quadratic < 0:
            raise ValueError("noise sigmas must be >= 0")
        if not 0 <= self.min_range < self.max_range:
            raise ValueError(
                f"need 0 <= min_range < max_range, got {self.min_range}, {self.max_range}"
            )
        if self.edge_threshold <= 0:
            raise ValueError(f"edge_threshold must be > 0, got {self.edge_threshold}")
        if self.edge_dilation < 0:
            raise ValueError(f"edge_dilation must be >= 0, got {self.edge_dilation}")
        for name in ("edge_dilation_prob", "speckle_prob"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {p}")


def stable_seed(*parts: object) -> int:
    """A 64-bit seed from text parts, the same in every process (unlike `hash`)."""
    text = "\x1f".join(str(p) for p in parts)
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(), "little")


def depth_edges(depth: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels whose depth differs from a 4-neighbour's by more than `threshold` (relative to the
    nearer of the two); both sides of a discontinuity are marked. Invalid depth is no edge."""
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float64)
    edges = np.zeros(z.shape, bool)
    for axis in (0, 1):
        a = z[:-1] if axis == 0 else z[:, :-1]
        b = z[1:] if axis == 0 else z[:, 1:]
        with np.errstate(invalid="ignore"):
            jump = np.abs(a - b) > threshold * np.fmin(a, b)
        if axis == 0:
            edges[:-1] |= jump
            edges[1:] |= jump
        else:
            edges[:, :-1] |= jump
            edges[:, 1:] |= jump
    return edges


class NoisyDepth:
    """A RealSense-like depth sensor (see `NoisyDepthParams`); deterministic per frame id."""

    name = "noisy"

    def __init__(self, params: NoisyDepthParams | None = None, **overrides: float) -> None:
        if params is not None and overrides:
            raise ValueError("give either params or keyword overrides, not both")
        self.params = params or NoisyDepthParams(**overrides)

    def __repr__(self) -> str:
        return f"NoisyDepth({self.params})"

    def __call__(self, gt_depth: np.ndarray, frame_id: str) -> np.ndarray:
        p = self.params
        rng = np.random.default_rng(stable_seed("noisy-depth", p.seed, frame_id))
        z = np.asarray(gt_depth, dtype=np.float64)
        valid = np.isfinite(z) & (z >= p.min_range) & (z <= p.max_range)
        # draw every random field in full, in a fixed order, so the noise at a pixel does not
        # depend on which other pixels are valid
        noise = rng.standard_normal(z.shape)
        edge_draw = rng.random(z.shape)
        speckle_draw = rng.random(z.shape)

        zz = np.where(np.isfinite(z), z, 0.0)
        out = zz + noise * (p.sigma_base + p.sigma_quadratic * zz * zz)
        edges = depth_edges(z, p.edge_threshold)
        if p.edge_dilation > 0:
            size = 2 * p.edge_dilation + 1
            near = ndimage.binary_dilation(edges, structure=np.ones((size, size), bool))
            edges |= near & (edge_draw < p.edge_dilation_prob)
        valid &= ~edges & (speckle_draw >= p.speckle_prob) & (out > 0)
        return np.where(valid, out, np.nan).astype(np.float32)


def depth_model(name: str, **params: float) -> DepthModel:
    """A depth model by name ("gt", "noisy" or one registered by the user), e.g.
    `depth_model("noisy", max_range=6.0)`; ValueError for an unknown name."""
    return get_depth_model(name, **params)
