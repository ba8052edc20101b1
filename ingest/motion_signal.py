"""Image motion per frame: how fast the road surface streams past the camera, in pixels/s.

Without a burned-in overlay the video has no clock of its own; its image motion is what ties
it to the drive log's speed (see `ingest.align`). Dense optical flow (Farneback, OpenCV) on a
small copy of the whole frame (or the profile's `[scene.motion]` rows): the magnitude at its
FAST_QUANTILE, i.e. of the nearest scenery streaming past. A flat hood, a dashboard, an empty
sky and a burned-in overlay show no motion at any speed; as long as they fill less than that
share of the frame they do not pull the signal down, whatever the mount. It grows with speed
(by a factor set by the mount and the scenery, which the alignment does not need) and drops to
the noise floor when the car stands.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

FLOW_WIDTH_PX: Final = 160  # flow on a copy this wide: ~1 ms a frame, ample for a median
FAST_QUANTILE: Final = 0.9


class MotionSignal:
    """Feed luma frames in order; `values()` gives the motion between each frame and the one
    before (NaN for the first), `times_s()` the midpoint times it describes."""

    def __init__(self, rows_px: tuple[int, int] | None = None):
        self._rows = rows_px
        self._last: np.ndarray | None = None
        self._last_t: float | None = None
        self._out: list[float] = []
        self._times: list[float] = []

    def _band(self, gray: np.ndarray) -> np.ndarray:
        top, bottom = self._rows or (0, gray.shape[0])
        band = gray[top:bottom]
        scale = FLOW_WIDTH_PX / band.shape[1]
        return cv2.resize(band, (FLOW_WIDTH_PX, max(8, round(band.shape[0] * scale))),
                          interpolation=cv2.INTER_AREA)

    def push(self, gray: np.ndarray, pts_s: float) -> None:
        small = self._band(gray)
        value = np.nan
        if self._last is not None and self._last_t is not None and pts_s > self._last_t:
            flow = cv2.calcOpticalFlowFarneback(self._last, small, None, 0.5, 3, 9, 3, 5, 1.1, 0)
            magnitude = np.hypot(flow[..., 0], flow[..., 1])
            value = float(np.quantile(magnitude, FAST_QUANTILE)) / (pts_s - self._last_t)
        self._out.append(value)
        self._times.append(pts_s if self._last_t is None else 0.5 * (pts_s + self._last_t))
        self._last, self._last_t = small, pts_s

    def values(self) -> np.ndarray:
        return np.asarray(self._out, dtype=np.float64)

    def times_s(self) -> np.ndarray:
        return np.asarray(self._times, dtype=np.float64)
