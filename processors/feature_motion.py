"""Horizontal image motion between frames a second or more apart, from matched features.

Dense optical flow follows the few pixels a scene moves between video frames. Between the
frames of a sparse sequence (one or two a second, as some datasets and event recorders keep
them) a turn slides the view by a third of its width or more, beyond what the flow can follow.
There ORB features are matched between consecutive frames, and those that one similarity
transform explains (RANSAC) give the horizontal shift instead, binned into the same 12 columns
as the flow blocks.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

FEATURE_WIDTH_PX: Final = 960  # the band is matched at this width
MIN_INLIERS: Final = 8
RANSAC_PX: Final = 3.0  # at FEATURE_WIDTH_PX
STILL_PX: Final = 0.5  # at FEATURE_WIDTH_PX: a match that moved less did not move


class FeatureShifts:
    """ORB keypoints of each band and the inlier shifts between two of them."""

    def __init__(self, n_features: int = 2000):
        self._orb = cv2.ORB_create(n_features, edgeThreshold=15, patchSize=15)
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)

    def describe(self, band_gray: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, float]:
        """(keypoint positions in band pixels, descriptors, band width) of one frame's band."""
        scale = FEATURE_WIDTH_PX / band_gray.shape[1]
        small = cv2.resize(band_gray, None, fx=scale, fy=scale,
                           interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
        keypoints, descriptors = self._orb.detectAndCompute(small, None)
        points = np.float32([k.pt for k in keypoints]).reshape(-1, 2) / scale
        return points, descriptors, float(band_gray.shape[1])

    def shifts(self, before, after) -> tuple[np.ndarray, np.ndarray]:
        """(x, dx) in band pixels of the matched keypoints that one similarity moves alike."""
        (p0, d0, width), (p1, d1, _) = before, after
        if d0 is None or d1 is None or len(p0) < MIN_INLIERS or len(p1) < MIN_INLIERS:
            return np.empty(0), np.empty(0)
        matches = self._matcher.match(d0, d1)
        if len(matches) < MIN_INLIERS:
            return np.empty(0), np.empty(0)
        a = p0[[m.queryIdx for m in matches]]
        b = p1[[m.trainIdx for m in matches]]
        # burned-in text, the hood and any frame border stay exactly put and would outvote the
        # scene: a match that did not move at all is not evidence (a halted car has none left)
        moved = np.abs(b - a).max(axis=1) * FEATURE_WIDTH_PX / width >= STILL_PX
        a, b = a[moved], b[moved]
        if len(a) < MIN_INLIERS:
            return np.empty(0), np.empty(0)
        _, inliers = cv2.estimateAffinePartial2D(
            a, b, method=cv2.RANSAC, ransacReprojThreshold=RANSAC_PX * width / FEATURE_WIDTH_PX)
        keep = inliers.ravel().astype(bool) if inliers is not None else np.zeros(len(a), bool)
        if keep.sum() < MIN_INLIERS:
            return np.empty(0), np.empty(0)
        return a[keep, 0], b[keep, 0] - a[keep, 0]


def column_signals(x_px: np.ndarray, dx_px: np.ndarray, width_px: float,
                   n_cols: int) -> tuple[float, float]:
    """(M1, M2) from feature shifts: M1 the median shift of all of them (a turn slides every
    column alike, and the forward expansion cancels between the two sides), M2 the median of
    the mirrored sums |col i| + |col n+1-i| of the outer column medians, as for the flow."""
    if not len(dx_px):
        return float("nan"), float("nan")
    cols = np.minimum((x_px / width_px * n_cols).astype(int), n_cols - 1)
    medians = np.array([np.median(dx_px[cols == c]) if (cols == c).any() else np.nan
                        for c in range(n_cols)])
    outer = n_cols // 2 - 1
    mirrored = np.abs(medians[:outer]) + np.abs(medians[::-1][:outer])
    m2 = float(np.nanmedian(mirrored)) if np.isfinite(mirrored).any() else float("nan")
    return float(np.median(dx_px)), m2
