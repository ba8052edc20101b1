"""Scene-camera calibration the user cannot give, estimated from the video itself.

The horizon row is where the road's parallel edges meet: the vanishing point of the lane and
curb lines ahead. Every `every_n`-th frame contributes its straight edges below the top quarter
(Canny + probabilistic Hough); each pair of a left- and a right-leaning edge meets at one
point, and the median row of all those points is the horizon. Bends and turns scatter their
points sideways, the median keeps the straight stretches' answer.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

MIN_TILT_DEG: Final = 15.0  # road edges ahead lean; facade lines and the hood edge do not
MAX_TILT_DEG: Final = 75.0
MIN_POINTS: Final = 20  # fewer meeting points than this: no estimate
MAX_SEGMENTS: Final = 12  # the longest edges of a frame are kept


def edge_segments(gray: np.ndarray, bottom_px: int) -> np.ndarray:
    """(n, 4) segments x0, y0, x1, y1 of the frame's longest leaning straight edges between the
    top quarter and `bottom_px` (the hood)."""
    h = gray.shape[0]
    top = h // 4
    band = gray[top:bottom_px]
    edges = cv2.Canny(cv2.GaussianBlur(band, (5, 5), 0), 40, 120)
    found = cv2.HoughLinesP(edges, 1, np.pi / 180, threshold=30, minLineLength=max(h // 15, 10),
                            maxLineGap=6)
    if found is None:
        return np.empty((0, 4))
    seg = found[:, 0, :].astype(float)
    seg[:, [1, 3]] += top
    dx, dy = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    tilt = np.degrees(np.abs(np.arctan2(dy, dx)))
    tilt = np.minimum(tilt, 180 - tilt)
    keep = (tilt >= MIN_TILT_DEG) & (tilt <= MAX_TILT_DEG)
    seg, length = seg[keep], np.hypot(dx, dy)[keep]
    return seg[np.argsort(-length)[:MAX_SEGMENTS]]


def meeting_rows(segments: np.ndarray, width_px: int) -> np.ndarray:
    """Rows where left-leaning edges meet right-leaning ones, within the frame's middle half."""
    slope = (segments[:, 3] - segments[:, 1]) / (segments[:, 2] - segments[:, 0])
    left, right = segments[slope < 0], segments[slope > 0]  # image rows grow downwards
    rows = []
    for a in left:
        for b in right:
            p = _meet(a, b)
            if p is not None and width_px * 0.25 <= p[0] <= width_px * 0.75:
                rows.append(p[1])
    return np.asarray(rows)


def _meet(a: np.ndarray, b: np.ndarray) -> tuple[float, float] | None:
    (x1, y1, x2, y2), (x3, y3, x4, y4) = a, b
    den = (x1 - x2) * (y3 - y4) - (y1 - y2) * (x3 - x4)
    if abs(den) < 1e-9:
        return None
    t = ((x1 - x3) * (y3 - y4) - (y1 - y3) * (x3 - x4)) / den
    return x1 + t * (x2 - x1), y1 + t * (y2 - y1)


class HorizonEstimator:
    """Collects meeting points from the frames it is shown; `row_px` is their median row, or
    None where the road showed too few straight edges (night, a queue of cars, all bends)."""

    def __init__(self, bottom_px: int, every_n: int = 10):
        self.bottom_px, self.every_n = bottom_px, every_n
        self._rows: list[np.ndarray] = []
        self._seen = 0

    def add(self, gray: np.ndarray) -> None:
        self._seen += 1
        if (self._seen - 1) % self.every_n:
            return
        segments = edge_segments(gray, self.bottom_px)
        if len(segments) >= 2:
            self._rows.append(meeting_rows(segments, gray.shape[1]))

    @property
    def n_points(self) -> int:
        return int(sum(len(r) for r in self._rows))

    def row_px(self) -> float | None:
        if self.n_points < MIN_POINTS:
            return None
        return float(np.median(np.concatenate(self._rows)))
