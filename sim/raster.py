"""A painter's-algorithm triangle rasteriser: which triangle each pixel sees, and where on it.

The simulator's head is a few thousand small triangles. OpenCV fills them far to near into an
index image (a few milliseconds; no GPU or OpenGL context), then each covered pixel gets its
barycentric weights in one vectorised step. Sorting whole triangles by depth is exact for
small triangles on surfaces that do not cut through each other, which is how the head's parts
are built (the skull is tucked behind the face).
"""

from __future__ import annotations

import cv2
import numpy as np

SUBPIXEL_BITS = 4


def rasterize(xy_px: np.ndarray, depth: np.ndarray, triangles: np.ndarray, width_px: int,
              height_px: int) -> tuple[np.ndarray, np.ndarray]:
    """(triangle index per pixel, -1 where none; barycentric weights per pixel, (H, W, 3)).

    `xy_px` (V, 2) are vertex positions in pixels (pixel centres at +0.5), `depth` (V,) grows
    away from the camera, `triangles` (T, 3) index the vertices. No back-face culling: the
    nearest triangle (by mean depth) wins.
    """
    index = np.full((height_px, width_px), -1, np.int32)
    fixed = np.round((xy_px - 0.5) * (1 << SUBPIXEL_BITS)).astype(np.int32)
    for t in np.argsort(-depth[triangles].mean(axis=1), kind="stable"):
        cv2.fillConvexPoly(index, fixed[triangles[t]], int(t), cv2.LINE_8, SUBPIXEL_BITS)
    ys, xs = np.nonzero(index >= 0)
    corners = xy_px[triangles[index[ys, xs]]]  # (N, 3, 2)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    x, y = xs + 0.5, ys + 0.5
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    area = np.where(np.abs(area) < 1e-9, 1e-9, area)
    w_a = ((b[:, 0] - x) * (c[:, 1] - y) - (b[:, 1] - y) * (c[:, 0] - x)) / area
    w_b = ((c[:, 0] - x) * (a[:, 1] - y) - (c[:, 1] - y) * (a[:, 0] - x)) / area
    weights = np.clip(np.stack([w_a, w_b, 1.0 - w_a - w_b], axis=1), 0.0, 1.0)
    weights /= weights.sum(axis=1, keepdims=True) + 1e-12
    bary = np.zeros((height_px, width_px, 3))
    bary[ys, xs] = weights
    return index.astype(np.int64), bary
