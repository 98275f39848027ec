"""Densification of a verified pair by optical flow: textured pixels of a with sensor depth,
away from depth holes, are predicted in b from the relative pose and their depth and tracked
there by Lucas-Kanade starting at the prediction; a track is kept when it returns to its start
(forward-backward), lands within `flow_geo_px` of the prediction and b's sensor depth there
agrees with the predicted depth. Confidence: `densify_confidence * (1 - e)`, e the larger of
the forward-backward and geometric errors, each relative to its limit."""

from __future__ import annotations

import cv2
import numpy as np

from pixelloop_bench.perception.pixel_geometry import MIN_Z, inside, lift, sample_depth
from pixelloop_bench.perception.types import View


def flow_matches(
    grey_a: np.ndarray,
    grey_b: np.ndarray,
    texture_a: np.ndarray,
    a: View,
    b: View,
    R: np.ndarray,  # noqa: N803
    t: np.ndarray,
    p,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matches (pixels a, pixels b, confidence) for textured pixels of a, tracked into b from
    where the relative pose x_b = R x_a + t and a's sensor depth predict them; `p`: the
    matcher's `ClassicalParams` (densify_*, lk_*, fb_px, flow_geo_px, occlusion_rel)."""
    intr = a.intrinsics
    # away from depth holes: those are edges, where the prediction is unreliable
    solid = cv2.erode(np.isfinite(a.depth).astype(np.uint8), np.ones((3, 3), np.uint8))
    cand = np.zeros(solid.shape, bool)
    cand[:: p.densify_stride, :: p.densify_stride] = True
    cand &= (solid > 0) & (texture_a >= p.densify_min_eig)
    vs, us = np.nonzero(cand)
    if len(us) > p.densify_max_points:
        best = np.argsort(-texture_a[vs, us], kind="stable")[: p.densify_max_points]
        vs, us = vs[best], us[best]
    pa = np.stack([us, vs], axis=1).astype(np.float64)
    q = lift(pa, a.depth[vs, us].astype(np.float64), intr) @ R.T + t
    zpred = q[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        pred = np.stack([intr.fx * q[:, 0] / zpred, intr.fy * q[:, 1] / zpred], 1)
    pred += (intr.cx, intr.cy)
    m = (zpred > MIN_Z) & inside(pred, intr, margin=1.0)
    pa, pred, zpred = pa[m], pred[m], zpred[m]
    if len(pa) == 0:
        return np.zeros((0, 2), np.int32), np.zeros((0, 2), np.int32), np.zeros(0, np.float32)
    lk = {
        "winSize": (p.lk_window, p.lk_window),
        "maxLevel": p.lk_levels,
        "criteria": (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, p.lk_iters, 0.01),
        "flags": cv2.OPTFLOW_USE_INITIAL_FLOW,
    }
    p0 = pa.astype(np.float32).reshape(-1, 1, 2)
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(grey_a, grey_b, p0, pred.astype(np.float32), **lk)
    back, st2, _ = cv2.calcOpticalFlowPyrLK(grey_b, grey_a, p1, p0.copy(), **lk)
    fb_err = np.linalg.norm(back.reshape(-1, 2) - pa, axis=1)
    rb = np.round(p1.reshape(-1, 2).astype(np.float64))
    geo_err = np.linalg.norm(rb - pred, axis=1)
    good = (st1.ravel() == 1) & (st2.ravel() == 1) & inside(rb, intr)
    good &= (fb_err <= p.fb_px) & (geo_err <= p.flow_geo_px)
    zb = sample_depth(b.depth, np.where(good[:, None], rb, 0.0))
    good &= np.abs(zb - zpred) <= p.occlusion_rel * zpred  # nan (no depth in b): False
    e = np.maximum(fb_err / p.fb_px, geo_err / p.flow_geo_px)
    conf = p.densify_confidence * np.clip(1.0 - e, 0.0, 1.0)
    return pa[good].astype(np.int32), rb[good].astype(np.int32), conf[good].astype(np.float32)
