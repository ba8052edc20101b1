"""Image motion per frame: how fast the road surface streams past the camera, in pixels/s.

Without a burned-in overlay the video has no clock of its own; its image motion is what ties
it to the drive log's speed (see `ingest.align`). Dense optical flow (Farneback, OpenCV) on a
small copy of the road band below the horizon and above the hood: its median magnitude grows
with speed (by a factor set by the mount, which the alignment does not need) and drops to the
noise floor when the car stands, whatever the other traffic does.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

FLOW_WIDTH_PX: Final = 160  # flow on a copy this wide: ~1 ms a frame, ample for a median
DEFAULT_BAND: Final = (0.55, 0.85)  # share of the height: below the horizon, above most hoods


class MotionSignal:
    """Feed luma frames in order; `values()` gives the motion of each (NaN for the first)."""

    def __init__(self, rows_px: tuple[int, int] | None = None):
        self._rows = rows_px
        self._last: np.ndarray | None = None
        self._last_t: float | None = None
        self._out: list[float] = []

    def _band(self, gray: np.ndarray) -> np.ndarray:
        h = gray.shape[0]
        top, bottom = self._rows or (int(DEFAULT_BAND[0] * h), int(DEFAULT_BAND[1] * h))
        band = gray[top:bottom]
        scale = FLOW_WIDTH_PX / band.shape[1]
        return cv2.resize(band, (FLOW_WIDTH_PX, max(8, round(band.shape[0] * scale))),
                          interpolation=cv2.INTER_AREA)

    def push(self, gray: np.ndarray, pts_s: float) -> None:
        small = self._band(gray)
        value = np.nan
        if self._last is not None and self._last_t is not None and pts_s > self._last_t:
            flow = cv2.calcOpticalFlowFarneback(self._last, small, None, 0.5, 2, 9, 2, 5, 1.1, 0)
            magnitude = np.hypot(flow[..., 0], flow[..., 1])
            value = float(np.median(magnitude)) / (pts_s - self._last_t)
        self._out.append(value)
        self._last, self._last_t = small, pts_s

    def values(self) -> np.ndarray:
        return np.asarray(self._out, dtype=np.float64)
