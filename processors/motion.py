"""Vehicle self-motion and turns [paper 4.3] from horizontal optical flow.

The scene band above the hood (1920x640 at 1080p) is resized to 480 px wide (4x down at
1080p) and DIS optical flow (ultrafast preset: ~1 ms at 480x160) gives the horizontal image
motion, in full-frame pixels, averaged in 12x4 blocks. M1 = median of the 2 central block
columns (a turn: the whole view slides sideways); M2 = median of the mirrored sums of the 5
outer column pairs, in magnitude (|col1| + |col12|, ...): large while moving (radial
expansion) or turning, its absolute minimum when stopped. Both are smoothed by a 15-frame
moving median.

Turns: M1 is converted to the camera's yaw rate (deg/s, + = left) through the focal length
and normalised by `ref_yaw_rate_dps`, so the paper's peak criteria (height 0.25, prominence
0.175, > 3 s apart) mean the same at any resolution or frame rate. A peak is a turn when the
vehicle travels >= 4.5 m between its start and end and moves >= 5 mph at the peak (speed from
the odometer around the peak, which ingest corrected for the overlay's lag); start and
end are where the peak falls back to its base (`extent_rel_height` of its prominence). Peaks
within one smoothing length of a window's edge are not complete turns and are dropped.
Consecutive turns to the same side with at most `piecemeal_max_gap_m` travelled between them
are one turn taken in pieces (our addition: the paper's > 3 s spacing would keep two). A turn
(after that merge) must be a junction's, not a road's bend (our addition): the heading changes
by >= `min_heading_change_deg` (20 deg) on an arc whose effective radius, span / heading change
in radians, is <= `max_turn_radius_m` (60 m). Junction turns are tight (kerb radii of 5-30 m),
bends gentle; the measure is geometric, so the speed a bend is taken at does not matter. On
held-out simulated cohorts (2026-12-21) true 90 deg turns read 34-111 deg at radii of 7-29 m,
the two false turns on bends 14 and 20 deg at 217 and 246 m.

Footage sparser than `coarse_below_fps` (image sequences kept at 1-2 frames a second) is
tracked by matched features instead (`processors.feature_motion`, our addition): M1 is then the
median shift of all matches, the yaw rate divides by each pair's own time step (such sequences
skip the stops), and there is no smoothing.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Final

import cv2
import numpy as np
import pyarrow as pa
from scipy.ndimage import median_filter

from drivelake.ingest.profile import CameraSpec
from drivelake.processors.base import DriveContext, Processor, utc
from drivelake.processors.feature_motion import FeatureShifts, column_signals

FLOW_WIDTH_PX: Final = 480
GRID_COLS, GRID_ROWS = 12, 4
MPH: Final = 0.44704


MIN_BAND_SHARE: Final = 0.25  # of the frame height: the flow band is never thinner


def motion_band(ctx: DriveContext) -> tuple[int, int]:
    """Rows of the flow band: `[scene.motion] rows_px` if given, else a band ending at the hood
    line (the stop-line ROI's bottom, else 5/6 of the height), 640/1080 of the height tall but
    reaching no higher above the horizon than 0.6x the horizon-to-hood span (the sky and
    rooftops carry no usable flow)."""
    spec = ctx.camera_spec
    sy = ctx.height_px / spec.size_px[1]
    if spec.motion_rows_px is not None:
        top, bottom = (round(v * sy) for v in spec.motion_rows_px)
        if not 0 <= top < bottom - 4 * GRID_ROWS <= ctx.height_px:
            raise ValueError(f"[scene.motion] rows_px {list(spec.motion_rows_px)} "
                             f"is not a band inside the {ctx.height_px}-row frame")
        return top, bottom
    box = spec.stopline_box_px
    bottom = round(box[3] * sy) if box else round(ctx.height_px * 5 / 6)
    bottom = min(max(bottom, ctx.height_px // 2), ctx.height_px)
    horizon_px = spec.geometry.horizon_row_px
    horizon = horizon_px * sy if horizon_px is not None else 0.45 * ctx.height_px
    top = max(bottom - ctx.height_px * 640 / 1080, horizon - 0.6 * max(bottom - horizon, 0.0))
    # a hood high in the frame, or a horizon guessed below it, leaves a sliver too thin for the
    # flow's pyramid (OpenCV's DIS crashed the process on one 27 px tall): keep a quarter
    top = min(top, bottom - ctx.height_px * MIN_BAND_SHARE)
    return max(0, round(top)), bottom


def flow_input(band: np.ndarray, scale: float) -> np.ndarray:
    """The band at `scale`: halved by Gaussian pyramid steps while it can be (3x cheaper than
    one area resize at 1080p), the rest by area resizing."""
    while scale <= 0.5 + 1e-9:
        band = cv2.pyrDown(band)
        scale *= 2.0
    if abs(scale - 1.0) > 1e-9:
        band = cv2.resize(band, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return band


def block_signals(flow_x: np.ndarray) -> tuple[float, float]:
    """(M1, M2) from a horizontal flow field split into 12x4 blocks."""
    h, w = flow_x.shape
    bh, bw = h // GRID_ROWS, w // GRID_COLS
    blocks = flow_x[: bh * GRID_ROWS, : bw * GRID_COLS].reshape(GRID_ROWS, bh, GRID_COLS, bw)
    grid = blocks.mean(axis=(1, 3))  # (4, 12)
    m1 = float(np.median(grid[:, 5:7]))
    mirrored = np.abs(grid[:, :5]) + np.abs(grid[:, ::-1][:, :5])  # |col1|+|col12|, ...
    return m1, float(np.median(mirrored))


def odometer_speed_mps(ctx: DriveContext, frame: int, half_window_s: float = 0.5) -> float:
    """Speed at a frame from the odometer over +-half_window_s: the lag-corrected
    reconstruction ingest integrated, not the overlay's held (and late) reading."""
    half = max(1, int(round(half_window_s * ctx.fps)))
    lo, hi = max(0, frame - half), min(len(ctx.frame_dist_m) - 1, frame + half)
    dt_s = ctx.frame_ts_s[hi] - ctx.frame_ts_s[lo]
    speed = (ctx.frame_dist_m[hi] - ctx.frame_dist_m[lo]) / dt_s if dt_s > 0 else math.nan
    return float(speed) if np.isfinite(speed) else float(ctx.frame_speed_mps[frame])


def heading_change_deg(frames: np.ndarray, yaw_dps: np.ndarray, fps: float) -> float:
    """|The heading change| over consecutive processed frames: the yaw rate integrated over
    the time between them (NaN rates, unmeasured frames, count as no turn)."""
    if len(frames) < 2:
        return 0.0
    rates = np.nan_to_num(np.asarray(yaw_dps, float)[:-1])
    return float(abs(np.sum(rates * np.diff(np.asarray(frames, float)) / fps)))


class Motion(Processor):
    name: ClassVar[str] = "motion"
    version: ClassVar[int] = 6
    camera: ClassVar[str] = "scene"
    tables: ClassVar[tuple[str, ...]] = ("motion", "turns")
    defaults: ClassVar[dict[str, float]] = {
        "smooth_frames": 15, "ref_yaw_rate_dps": 20.0,
        "min_peak_height": 0.25, "min_peak_prominence": 0.175, "min_peak_spacing_s": 3.0,
        "min_span_m": 4.5, "min_peak_speed_mps": 5 * MPH, "extent_rel_height": 0.9,
        "piecemeal_max_gap_m": 10.0,  # our addition: same-side turns this close are one
        "min_heading_change_deg": 20.0,  # our addition: a turn changes the heading ...
        "max_turn_radius_m": 60.0,  # ... on a tight arc; a road's bend is gentler
        "hfov_deg": 110.0,  # a typical dashcam's, where the profile's [scene.camera] gives none
        "coarse_below_fps": 5.0,  # our addition: sparser footage is tracked by matched features
    }

    @classmethod
    def profile_inputs(cls, camera_spec: CameraSpec) -> dict[str, Any]:
        """The band's rows (given, or from the hood line under the ROI and the horizon) and
        the field of view; the ROI's columns do not matter here."""
        box = camera_spec.stopline_box_px
        return {"size_px": camera_spec.size_px, "motion_rows_px": camera_spec.motion_rows_px,
                "hood_row_px": box[3] if box else None,
                "horizon_row_px": camera_spec.geometry.horizon_row_px,
                "hfov_deg": camera_spec.geometry.hfov_deg}

    def __init__(self, ctx: DriveContext, overrides=None):
        super().__init__(ctx, overrides)
        self.band = motion_band(ctx)
        hfov = ctx.camera_spec.geometry.hfov_deg or self.params["hfov_deg"]
        self.focal_px = (ctx.width_px / 2) / math.tan(math.radians(hfov / 2))
        self.scale = FLOW_WIDTH_PX / ctx.width_px
        self._coarse = ctx.fps < self.params["coarse_below_fps"]
        self._features = FeatureShifts() if self._coarse else None
        self._flow = (None if self._coarse
                      else cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST))
        self._prev: tuple[int, object] | None = None
        self.m1: dict[int, float] = {}
        self.m2: dict[int, float] = {}

    @property
    def smooth_frames(self) -> int:
        return 1 if self._coarse else int(self.params["smooth_frames"])

    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        top, bottom = self.band
        if self._coarse:
            seen = self._features.describe(gray[top:bottom])
            if self._prev is not None and self._prev[0] == index - 1:
                x_px, dx_px = self._features.shifts(self._prev[1], seen)
                self.m1[index], self.m2[index] = column_signals(x_px, dx_px, seen[2], GRID_COLS)
            self._prev = (index, seen)
            return
        small = np.ascontiguousarray(flow_input(gray[top:bottom], self.scale))
        if self._prev is not None and self._prev[0] == index - 1:
            flow = self._flow.calc(self._prev[1], small, None)
            m1, m2 = block_signals(flow[:, :, 0] / self.scale)
            self.m1[index], self.m2[index] = m1, m2
        self._prev = (index, small)

    def _yaw_rate_dps(self, frames: np.ndarray, m1_px: np.ndarray) -> np.ndarray:
        """Camera yaw rate (+ left) from M1: per video frame, or per each pair's time step."""
        per_frame_deg = np.degrees(np.arctan(m1_px / self.focal_px))
        if not self._coarse:
            return per_frame_deg * self.ctx.fps
        ts = self.ctx.frame_ts_s
        step_s = np.array([ts[k] - ts[k - 1] if k > 0 else np.nan for k in frames])
        with np.errstate(invalid="ignore"):
            return np.nan_to_num(per_frame_deg / np.where(step_s > 0, step_s, np.nan))

    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        rows, turns = [], []
        for first, last in windows:
            frames = np.arange(first, last + 1)
            m1 = np.array([self.m1.get(int(k), np.nan) for k in frames])
            m2 = np.array([self.m2.get(int(k), np.nan) for k in frames])
            m1s, m2s = self._smooth(m1), self._smooth(m2)
            yaw_dps = self._yaw_rate_dps(frames, m1s)
            for k, a, b, c, d, y in zip(frames, m1, m2, m1s, m2s, yaw_dps, strict=True):
                if not np.isnan(a):
                    rows.append({"frame": int(k), "m1_px": a, "m2_px": b, "m1_smooth_px": c,
                                 "m2_smooth_px": d, "yaw_rate_dps": y})
            turns += [t for t in self._merge_piecemeal(self._turns(frames, yaw_dps))
                      if self._tight_enough(t)]
        for n, turn in enumerate(turns, start=1):
            turn["turn_no"] = n
        return {"motion": self.rows_table("motion", rows), "turns": self.rows_table("turns", turns)}

    def _tight_enough(self, turn: dict[str, object]) -> bool:
        """A junction's turn, not a road's bend: the heading changes by at least
        `min_heading_change_deg` over an arc whose effective radius (span / heading change in
        radians) is at most `max_turn_radius_m`."""
        heading_deg = float(turn["heading_change_deg"])
        radius_m = float(turn["span_m"]) / max(math.radians(heading_deg), 1e-9)
        return (heading_deg >= self.params["min_heading_change_deg"]
                and radius_m <= self.params["max_turn_radius_m"])

    def _merge_piecemeal(self, turns: list[dict[str, object]]) -> list[dict[str, object]]:
        """One turn from consecutive same-direction turns with at most `piecemeal_max_gap_m`
        travelled between them (a turn taken in pieces, creeping or waiting in between)."""
        dist = self.ctx.frame_dist_m
        out: list[dict[str, object]] = []
        for turn in turns:
            prev = out[-1] if out else None
            if (prev is not None and prev["direction"] == turn["direction"]
                    and dist[turn["start_frame"]] - dist[prev["end_frame"]]
                    <= self.params["piecemeal_max_gap_m"]):
                top = prev if prev["peak_height"] >= turn["peak_height"] else turn
                merged = {**top, "start_frame": prev["start_frame"], "end_frame": turn["end_frame"],
                          "start_ts_utc": prev["start_ts_utc"], "end_ts_utc": turn["end_ts_utc"]}
                merged["span_m"] = float(dist[merged["end_frame"]] - dist[merged["start_frame"]])
                merged["heading_change_deg"] = (prev["heading_change_deg"]
                                                + turn["heading_change_deg"])
                out[-1] = merged
            else:
                out.append(turn)
        return out

    def _smooth(self, values: np.ndarray) -> np.ndarray:
        filled = np.where(np.isnan(values), 0.0, values)
        return median_filter(filled, size=self.smooth_frames, mode="nearest")

    def _turns(self, frames: np.ndarray, yaw_dps: np.ndarray) -> list[dict[str, object]]:
        from scipy.signal import find_peaks, peak_widths  # ~2 s to import: only when needed

        p, ctx = self.params, self.ctx
        strength = np.abs(yaw_dps) / p["ref_yaw_rate_dps"]
        peaks, _ = find_peaks(strength, height=p["min_peak_height"],
                              prominence=p["min_peak_prominence"],
                              distance=max(1, int(p["min_peak_spacing_s"] * ctx.fps)))
        if not len(peaks):
            return []
        _, _, left, right = peak_widths(strength, peaks, rel_height=p["extent_rel_height"])
        edge = self.smooth_frames  # the smoothing is one-sided there: no complete turn
        out = []
        for peak, lo, hi in zip(peaks, left, right, strict=True):
            if peak < edge or peak >= len(frames) - edge:
                continue
            ilo, ihi = int(math.floor(lo)), int(math.ceil(hi))
            start, end = int(frames[ilo]), int(frames[ihi])
            top = int(frames[peak])
            span = float(ctx.frame_dist_m[end] - ctx.frame_dist_m[start])
            speed = odometer_speed_mps(ctx, top)
            if not (span >= p["min_span_m"] and speed >= p["min_peak_speed_mps"]):
                continue
            out.append({"direction": "left" if yaw_dps[peak] > 0 else "right",
                        "start_frame": start, "peak_frame": top, "end_frame": end,
                        "start_ts_utc": utc(ctx.frame_ts_s[start]),
                        "peak_ts_utc": utc(ctx.frame_ts_s[top]),
                        "end_ts_utc": utc(ctx.frame_ts_s[end]),
                        "peak_height": float(strength[peak]), "span_m": span,
                        "peak_speed_mps": speed,
                        "heading_change_deg": heading_change_deg(frames[ilo:ihi + 1],
                                                                 yaw_dps[ilo:ihi + 1], ctx.fps)})
        return out
