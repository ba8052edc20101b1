"""Image motion per frame: how fast the road surface streams past the camera.

Without a burned-in overlay the video has no clock of its own; its image motion is what ties
it to the drive log's speed (see `ingest.align`), by correlation, so it should grow in
proportion to the speed, whatever the scenery. Dense optical flow (Farneback, OpenCV) on a
small copy of the frame, measured two ways:

- **whole frame** (always): the flow magnitude at its FAST_QUANTILE over the whole frame (or
  the profile's `[scene.motion]` rows), i.e. of the nearest scenery streaming past. A flat
  hood, a dashboard, an empty sky and a burned-in overlay show no motion at any speed; as
  long as they fill less than that share of the frame they do not pull the signal down,
  whatever the mount. It grows with speed by a factor the scenery sets.
- **ground** (where the horizon row is known: the profile's `[scene.camera] horizon_row_px`,
  which `calibrate` writes): the downward flow of the road ahead, in the lane's columns, from
  just below the horizon to the hood. A point of a level road `r` rows below the horizon
  moves down by `speed * r**2 / (focal * height)` pixels a second, so each row's median flow
  over `r**2` estimates `speed / (focal * height)` (1 / (pixel s)) whatever stands beside the
  road; the median over rows is the value. It needs texture on the road at the copy's width.

Both drop to the noise floor when the car stands.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

FLOW_WIDTH_PX: Final = 160  # whole-frame flow on a copy this wide: ~1 ms a frame
FAST_QUANTILE: Final = 0.9
GROUND_WIDTH_PX: Final = 320  # the road band on a copy this wide (flows stay trackable)
GROUND_TOP_SHARE: Final = 0.1  # the band starts this far from the horizon toward the hood
LANE_COLUMNS: Final = (0.3, 0.7)  # the share of the width the lane ahead fills
MIN_GROUND_ROWS: Final = 6


class MotionSignal:
    """Feed luma frames in order; `values(measure)` gives the motion between each frame and
    the one before (NaN for the first), `times_s()` the midpoint times it describes.

    `rows_px`: the band the whole-frame measure looks at (top, bottom); `ground_px`: the
    horizon row and the hood's top row, which add the ground measure (video pixels). Which
    of the two follows the log's speed better is for the alignment to find: the ground one
    on a simulated city (r 0.97 against 0.92), the whole frame on the real Udacity highway,
    whose plain asphalt at the width the flow runs at gives the lane's rows nothing to track."""

    def __init__(self, rows_px: tuple[int, int] | None = None,
                 ground_px: tuple[float, int] | None = None):
        self._rows = rows_px
        self._horizon, self._hood = ground_px or (None, 0)
        self._last: dict[str, np.ndarray] = {}
        self._last_t: float | None = None
        self._out: dict[str, list[float]] = {"whole frame": []}
        self._times: list[float] = []
        self._band_rows: np.ndarray | None = None  # ground: each copy row's depth below horizon
        self._ground_scale = 1.0  # ground: copy pixels per video pixel

    @property
    def measures(self) -> list[str]:
        """'whole frame', and 'ground' where a road band lies between horizon and hood."""
        return list(self._out)

    def _ground_band(self, gray: np.ndarray) -> np.ndarray | None:
        width = gray.shape[1]
        bottom = min(self._hood, gray.shape[0])
        top = int(np.ceil(self._horizon + GROUND_TOP_SHARE * (bottom - self._horizon)))
        scale = GROUND_WIDTH_PX / width
        if top < 0 or (bottom - top) * scale < MIN_GROUND_ROWS:
            return None
        small = cv2.resize(gray[top:bottom], (GROUND_WIDTH_PX, round((bottom - top) * scale)),
                           interpolation=cv2.INTER_AREA)
        if self._band_rows is None:  # in video pixels below the horizon, per copy row
            self._band_rows = top + (np.arange(small.shape[0]) + 0.5) / scale - self._horizon
            self._ground_scale = scale
        return small

    def _whole_band(self, gray: np.ndarray) -> np.ndarray:
        top, bottom = self._rows or (0, gray.shape[0])
        band = gray[top:bottom]
        scale = FLOW_WIDTH_PX / band.shape[1]
        return cv2.resize(band, (FLOW_WIDTH_PX, max(8, round(band.shape[0] * scale))),
                          interpolation=cv2.INTER_AREA)

    def _ground_speed(self, before: np.ndarray, after: np.ndarray) -> float:
        """Median over rows of the lane's downward flow over depth-below-horizon squared."""
        flow = cv2.calcOpticalFlowFarneback(before, after, None, 0.5, 4, 13, 3, 5, 1.1, 0)
        width = flow.shape[1]
        lane = flow[:, int(LANE_COLUMNS[0] * width):int(LANE_COLUMNS[1] * width), 1]
        down_px = np.median(lane, axis=1) / self._ground_scale
        return float(np.median(down_px / self._band_rows ** 2))

    @staticmethod
    def _fast_scenery(before: np.ndarray, after: np.ndarray) -> float:
        flow = cv2.calcOpticalFlowFarneback(before, after, None, 0.5, 3, 9, 3, 5, 1.1, 0)
        return float(np.quantile(np.hypot(flow[..., 0], flow[..., 1]), FAST_QUANTILE))

    def push(self, gray: np.ndarray, pts_s: float) -> None:
        bands = {"whole frame": self._whole_band(gray)}
        if self._horizon is not None:
            ground = self._ground_band(gray)
            if ground is None:  # no road band between horizon and hood: the whole frame only
                self._horizon = None
            else:
                bands["ground"] = ground
                self._out.setdefault("ground", [])
        moved = self._last_t is not None and pts_s > self._last_t
        for name, band in bands.items():
            value = np.nan
            if moved and name in self._last:
                measure = self._ground_speed if name == "ground" else self._fast_scenery
                value = measure(self._last[name], band) / (pts_s - self._last_t)
            self._out[name].append(value)
        self._times.append(pts_s if self._last_t is None else 0.5 * (pts_s + self._last_t))
        self._last, self._last_t = bands, pts_s

    def values(self, measure: str = "whole frame") -> np.ndarray:
        return np.asarray(self._out[measure], dtype=np.float64)

    def times_s(self) -> np.ndarray:
        return np.asarray(self._times, dtype=np.float64)
