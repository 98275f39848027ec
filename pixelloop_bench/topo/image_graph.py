"""The image-level topological map of GNM-style navigation: one node per map frame, edges
between consecutive frames of the map run and between the frames of each loop pair, every edge
one hop (the temporal distance a GNM-style model predicts, counted instead of learnt).

A loop closes a loop between two whole images: planning over it can take the shortcut, but
unlike the pixel-level map it says nothing about which part of either image leads on.

`plan_to` plans (Dijkstra over hops, as GNM-Adapted does); `greedy_to` does not (as the public
GNM): the distance to the goal is the temporal one, frames apart in the map run, and the next
frame is the neighbour, along the run or across a loop, that is fewest frames from the goal.
A loop is then taken only where it lands nearer the goal in time; one that needs a step away
from the goal first is never found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra


def image_graph(n_frames: int, loops: list[tuple[int, int]]) -> csr_matrix:
    """Symmetric (n, n) adjacency: consecutive frames and loop pairs, weight 1."""
    if n_frames < 1:
        raise ValueError(f"an image graph needs at least one frame, got {n_frames}")
    chain = np.arange(n_frames - 1)
    pairs = [(int(i), int(j)) for i, j in loops if i != j]
    for i, j in pairs:
        if not (0 <= i < n_frames and 0 <= j < n_frames):
            raise ValueError(f"loop pair ({i}, {j}) outside the map run's {n_frames} frames")
    a = np.concatenate([chain, [i for i, _ in pairs]]).astype(np.intp)
    b = np.concatenate([chain + 1, [j for _, j in pairs]]).astype(np.intp)
    rows, cols = np.concatenate([a, b]), np.concatenate([b, a])
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_frames, n_frames)).tocsr()
    adj.data[:] = 1.0  # a pair given twice (or both ways) is still one hop
    return adj


@dataclass(frozen=True)
class ImagePlan:
    """Hops to the goal frame from every frame, and the next frame on a shortest path."""

    goal: int
    hops: np.ndarray  # (n,) float, inf where the goal cannot be reached
    next_frame: np.ndarray  # (n,) int, -1 at the goal and where it cannot be reached

    def path(self, start: int, max_len: int | None = None) -> list[int]:
        """Frames from `start` to the goal along the plan (just [start] if unreachable)."""
        out = [int(start)]
        limit = len(self.hops) if max_len is None else max_len
        while self.next_frame[out[-1]] >= 0 and len(out) < limit:
            out.append(int(self.next_frame[out[-1]]))
        return out


def plan_to(adjacency: csr_matrix, goal: int) -> ImagePlan:
    """Shortest hop counts to `goal` and each frame's next hop towards it."""
    hops, pred = dijkstra(adjacency, directed=False, indices=int(goal), return_predecessors=True)
    nxt = np.where(pred >= 0, pred, -1).astype(np.intp)
    nxt[int(goal)] = -1
    return ImagePlan(int(goal), hops, nxt)


def greedy_to(adjacency: csr_matrix, goal: int) -> ImagePlan:
    """Temporal distances |f - goal| and each frame's greedy next hop: the neighbour nearest
    the goal in time (along the run, one frame nearer, is always a candidate)."""
    n = adjacency.shape[0]
    if not 0 <= goal < n:
        raise ValueError(f"goal frame {goal} outside the map run's {n} frames")
    frames = np.arange(n)
    distance = np.abs(frames - goal).astype(np.float64)
    nxt = np.full(n, -1, np.intp)
    indptr, indices = adjacency.indptr, adjacency.indices
    for f in frames:
        neighbours = indices[indptr[f] : indptr[f + 1]]
        if f == goal or not len(neighbours):
            continue
        best = neighbours[np.argmin(distance[neighbours])]
        if distance[best] < distance[f]:
            nxt[f] = best
    return ImagePlan(int(goal), distance, nxt)
