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

Both drop to the noise floor when the car stands. A third measure follows the heading:

- **turn** (always): the sideways flow of the distant scenery, which a turn shifts as a whole
  (to the left in the image as the car turns right) while driving straight streams it apart
  symmetrically. The median horizontal flow above the horizon (the band's upper half where
  the horizon is unknown), negated, in frame widths a second: it grows with the heading rate,
  the sign included, and is tied to the rate of the log's course (`ingest.align.course_rate`).
  The median is over every pixel of the band, the plain sky included (the flow carries the
  motion into it): on three simulated drives with turns it followed the true heading rate with
  r 0.88-0.96, where the median of the textured pixels alone (0.49-0.93) was taken by a car
  crossing before a waiting ego, or a wiper.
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
        self._out: dict[str, list[float]] = {"whole frame": [], "turn": []}
        self._times: list[float] = []
        self._band_rows: np.ndarray | None = None  # ground: each copy row's depth below horizon
        self._ground_scale = 1.0  # ground: copy pixels per video pixel

    @property
    def measures(self) -> list[str]:
        """'whole frame' and 'turn', and 'ground' where a road band lies between horizon and
        hood."""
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

    def _distant_rows(self, band_rows: int, gray_rows: int) -> int:
        """How many of the whole band's top rows show the distant scenery: down to the
        horizon where it is known, else the upper half."""
        top, bottom = self._rows or (0, gray_rows)
        if self._horizon is None or not top <= self._horizon < bottom:
            return max(2, band_rows // 2)
        return max(2, round((self._horizon - top) / (bottom - top) * band_rows))

    def _whole_frame(self, before: np.ndarray, after: np.ndarray,
                     gray_rows: int) -> tuple[float, float]:
        """(fast-scenery flow in copy pixels, the distant scenery's sideways shift in frame
        widths, + when the scene moves left: a turn to the right) between two band copies."""
        flow = cv2.calcOpticalFlowFarneback(before, after, None, 0.5, 3, 9, 3, 5, 1.1, 0)
        fast = float(np.quantile(np.hypot(flow[..., 0], flow[..., 1]), FAST_QUANTILE))
        rows = self._distant_rows(before.shape[0], gray_rows)
        return fast, -float(np.median(flow[:rows, :, 0])) / before.shape[1]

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
        values = dict.fromkeys(self._out, np.nan)
        if moved:
            dt_s = pts_s - self._last_t
            fast, turn = self._whole_frame(self._last["whole frame"], bands["whole frame"],
                                           gray.shape[0])
            values["whole frame"], values["turn"] = fast / dt_s, turn / dt_s
            if "ground" in bands and "ground" in self._last:
                values["ground"] = self._ground_speed(self._last["ground"], bands["ground"]) / dt_s
        for name, value in values.items():
            self._out[name].append(value)
        self._times.append(pts_s if self._last_t is None else 0.5 * (pts_s + self._last_t))
        self._last, self._last_t = bands, pts_s

    def values(self, measure: str = "whole frame") -> np.ndarray:
        return np.asarray(self._out[measure], dtype=np.float64)

    def times_s(self) -> np.ndarray:
        return np.asarray(self._times, dtype=np.float64)
