"""The relative pose of two RGB-D views taken by cameras that move on a plane.

The robot's camera sits at a fixed height and looks horizontally, so any two of its views (a
map frame and the live image, or two map frames) differ by a turn about the vertical axis and
a horizontal translation: 3 degrees of freedom instead of PnP's 6. Two matches with depth in
both views fix such a pose, and one match already has to keep its height (camera y) in both
views. That makes hypotheses cheap enough to try every pair of the best candidates
(deterministic, no random sampling), and it finds the pose at inlier ratios where 4-point PnP
RANSAC with a few hundred draws does not: the wide-baseline views of a robot off the mapped
route, where a few percent of the descriptor matches are right.

Camera frames are OpenCV's (x right, y down, z forward); a pose maps x_b = R x_a + t with R a
rotation about y and t_y = 0.
"""

from __future__ import annotations

import numpy as np

MIN_BASE = 0.2  # metres: two points closer than this fix the turn too loosely


def rotation_about_y(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about the camera's vertical axis, given cos and sin of the turn."""
    c, s = np.asarray(c, float), np.asarray(s, float)
    R = np.zeros((*c.shape, 3, 3))  # noqa: N806
    R[..., 0, 0], R[..., 0, 2] = c, s
    R[..., 1, 1] = 1.0
    R[..., 2, 0], R[..., 2, 2] = -s, c
    return R


def height_consistent(pa: np.ndarray, pb: np.ndarray, tol: float, rel: float) -> np.ndarray:
    """Matches whose 3D points (camera frames a and b) lie at the same height in both views,
    within tol + rel * (the larger depth): depth noise and pixel error grow with range."""
    z = np.maximum(pa[:, 2], pb[:, 2])
    return np.abs(pa[:, 1] - pb[:, 1]) <= tol + rel * z


def pair_hypotheses(
    pa: np.ndarray, pb: np.ndarray, tol: float, rel: float
) -> tuple[np.ndarray, np.ndarray]:
    """Planar poses (R (H, 3, 3), t (H, 3)) fixed by every pair of matches i < j whose two
    points are as far apart in view a as in view b (a rigid motion keeps distances) and at
    least `MIN_BASE` apart; in the order of the pairs (i, then j)."""
    i, j = np.triu_indices(len(pa), 1)
    ua = pa[j][:, [0, 2]] - pa[i][:, [0, 2]]  # horizontal (x, z) offsets
    ub = pb[j][:, [0, 2]] - pb[i][:, [0, 2]]
    la, lb = np.hypot(*ua.T), np.hypot(*ub.T)
    z = np.maximum.reduce([pa[i, 2], pa[j, 2], pb[i, 2], pb[j, 2]])
    ok = (np.minimum(la, lb) >= MIN_BASE) & (np.abs(la - lb) <= 2 * (tol + rel * z))
    i, j, ua, ub = i[ok], j[ok], ua[ok], ub[ok]
    # the turn taking ua to ub; x_b = c x_a + s z_a, z_b = -s x_a + c z_a
    ang = np.arctan2(ub[:, 1], ub[:, 0]) - np.arctan2(ua[:, 1], ua[:, 0])
    c, s = np.cos(ang), -np.sin(ang)
    R = rotation_about_y(c, s)  # noqa: N806
    mid_a, mid_b = (pa[i] + pa[j]) / 2, (pb[i] + pb[j]) / 2
    t = mid_b - np.einsum("hkl,hl->hk", R, mid_a)
    t[:, 1] = 0.0
    return R, t


def count_inliers(
    R: np.ndarray,  # noqa: N803
    t: np.ndarray,
    pts: np.ndarray,
    px: np.ndarray,
    K: np.ndarray,  # noqa: N803
    threshold: float,
) -> np.ndarray:
    """(H,) number of points (N, 3) of view a that each pose projects within `threshold`
    pixels of their matched pixel (N, 2) in view b."""
    q = np.einsum("hkl,nl->hnk", R, pts) + t[:, None, :]
    z = q[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * q[..., 0] / z + K[0, 2]
        v = K[1, 1] * q[..., 1] / z + K[1, 2]
        err2 = (u - px[:, 0]) ** 2 + (v - px[:, 1]) ** 2
        return ((z > 0.05) & (err2 <= threshold**2)).sum(axis=1)


def best_planar_pose(
    pa: np.ndarray,
    pb: np.ndarray,
    pts: np.ndarray,
    px: np.ndarray,
    K: np.ndarray,  # noqa: N803
    threshold: float,
    tol: float = 0.03,
    rel: float = 0.02,
    stages: tuple[int, ...] = (),
    enough: int = 0,
) -> tuple[np.ndarray, np.ndarray, int] | None:
    """The pair hypothesis from matches with depth in both views (pa, pb: their 3D points, in
    order of preference) that projects the most points `pts` of view a within `threshold`
    pixels of their pixels `px` in view b; None when no pair makes a hypothesis.

    `stages`: try the pairs among the first k matches for each k in turn, and stop at the first
    stage whose best pose has at least `enough` inliers (near views: a few dozen hypotheses
    instead of thousands); the last stage takes every match."""
    keep = height_consistent(pa, pb, tol, rel)
    pa, pb = pa[keep], pb[keep]
    best = None
    for k in (*(k for k in stages if k < len(pa)), len(pa)):
        R, t = pair_hypotheses(pa[:k], pb[:k], tol, rel)  # noqa: N806
        if len(R) == 0:
            continue
        counts = np.concatenate(
            [
                count_inliers(R[i : i + 512], t[i : i + 512], pts, px, K, threshold)
                for i in range(0, len(R), 512)
            ]
        )
        i = int(np.argmax(counts))  # the first of equals: deterministic
        if best is None or counts[i] > best[2]:
            best = (R[i], t[i], int(counts[i]))
        if best[2] >= enough > 0:
            break
    return best
