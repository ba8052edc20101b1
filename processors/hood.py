"""Where the ego's hood starts, from the frames: the bottom rows that hardly change.

The road and everything on it slide past a forward camera; its own hood does not (only its
reflections drift). Frames about a second apart are shrunk to 160 px wide; a row's change is
the median over its columns of the mean absolute difference between consecutive samples. The
scene's change is the 75th percentile over the rows of the lower half; the hood is the band of
rows, counted up from the bottom edge, that change by less than 0.3 of that. No estimate where
fewer than 8 samples were seen, the scene itself hardly moved (a parked car), or the band
reaches above 45 % of the frame; a band under 2 % of the frame is no hood in view.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

SAMPLE_EVERY_S: Final = 1.0
SAMPLE_WIDTH_PX: Final = 160
MAX_SAMPLES: Final = 120
MIN_SAMPLES: Final = 8
MIN_SCENE_CHANGE: Final = 2.0  # grey levels between samples: below this the view stood still
STILL_RATIO: Final = 0.3
MAX_HOOD_SHARE: Final = 0.45
MIN_HOOD_SHARE: Final = 0.02


class HoodRows:
    """Gathers sample frames of one drive and estimates its hood row (see the module note)."""

    def __init__(self, fps: float):
        self.every = max(1, round(fps * SAMPLE_EVERY_S))
        self.samples: list[np.ndarray] = []
        self.height_px = 0

    def add(self, index: int, gray: np.ndarray) -> None:
        if index % self.every or len(self.samples) >= MAX_SAMPLES:
            return
        h, w = gray.shape[:2]
        self.height_px = h
        small_h = max(8, round(h * SAMPLE_WIDTH_PX / w))
        self.samples.append(cv2.resize(gray, (SAMPLE_WIDTH_PX, small_h),
                                       interpolation=cv2.INTER_AREA).astype(np.float32))

    def row_change(self) -> np.ndarray:
        """Per sample row, the median over columns of the mean change between samples."""
        stack = np.stack(self.samples)
        return np.median(np.abs(np.diff(stack, axis=0)).mean(axis=0), axis=1)

    def hood_row_px(self) -> float | None:
        """The hood's top row in frame pixels, or None without an estimate (see the module note)."""
        if len(self.samples) < MIN_SAMPLES:
            return None
        change = self.row_change()
        rows = len(change)
        scene = float(np.percentile(change[rows // 2:], 75))
        if scene < MIN_SCENE_CHANGE:
            return None
        moving = np.flatnonzero(change >= STILL_RATIO * scene)
        top = int(moving[-1]) + 1 if moving.size else 0  # first still row below the last moving
        share = (rows - top) / rows
        if share > MAX_HOOD_SHARE or share < MIN_HOOD_SHARE:
            return None
        return top * self.height_px / rows
