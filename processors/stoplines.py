"""Stop-line detection [paper 4.2]: an intensity profile across a ROI above the hood.

Per frame, the ROI (500x100 at 1920x1080, from the profile, scaled) is read in gray, tilted
from -4 to +8 deg in 1 deg steps (a shear per column: the angles are small), and averaged
along each row; the tilt whose profile peaks highest is kept. That profile is normalised to
its own range (0 = darkest row, 1 = brightest), so the limits hold under any exposure: a worn
line on a dark road is 0.1 of white above the asphalt, a fresh one in sun 0.5. Peaks of height
>= 0.5, prominence >= 0.17 and width 2.5-12 px (at 1080p; with the camera's geometry, see
below, up to the rows a `max_line_m` deep line spans at the peak's row where that is more)
are line candidates, if they also
stand `min_contrast` (0.04 of white) above their base (on a blank road the range is noise) and
across `min_coverage` (40 %) of the ROI's width (an arrow's stem or a letter is narrower). A
real stop line appears in >= 5 consecutive frames, first in the top half of the ROI, moving
down into the bottom half while the vehicle travels >= 1 m; the vehicle crosses it 1 m after
its last frame. A chain may skip up to `max_gap_frames` frames (our addition, not the
paper's): near the hood a line's rows can widen past the width limit or a wiper can hide it
for a frame or two, and ending the chain there would put the crossing early.
Where the profile gives the camera's geometry (`[scene.camera]` height_m, hfov_deg, and
horizon_row_px or else the horizon estimated from the video's vanishing point,
`processors.calibration`), the 1 m is counted from where the line last was rather than from the
ROI's bottom: a line last seen a little above it (the vehicle halted just short of it, say)
still has that ground distance to go. With `bumper_ahead_m` too (camera to front bumper, a tape
measure's reading), the crossing is where the bumper reaches the line's ground position, not
1 m on: the paper's 1 m holds only for a camera whose hood hides about 1 m past the bumper (our
refinements; without the geometry, the paper's rule).
A chain whose tilt sweeps by more than `max_angle_spread_deg` is refused (also ours): that is a
lane or crosswalk edge the vehicle turns across, while a stop line it drives up to keeps its
tilt within a degree or two.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, ClassVar, Final

import numpy as np
import pyarrow as pa

from drivelake.ingest.profile import CameraSpec
from drivelake.processors.base import DriveContext, Processor, profile_box, utc
from drivelake.processors.calibration import HorizonEstimator

REFERENCE_HEIGHT_PX: Final = 1080.0
COLUMN_STEP: Final = 4  # every 4th ROI column is enough for a row mean


def roi_box(ctx: DriveContext) -> tuple[int, int, int, int]:
    """The profile's stop-line ROI in this video's pixels; ValueError if unusable."""
    return profile_box(ctx, "stopline")


def ground_distance(ctx: DriveContext, horizon_row_px: float | None = None):
    """row -> metres ahead on a flat road, from the profile's `[scene.camera]` height_m and
    hfov_deg and its horizon_row_px, else `horizon_row_px` (estimated from the video, in this
    video's pixels); None without all three."""
    camera = ctx.camera_spec.geometry
    if camera.height_m is None or camera.hfov_deg is None:
        return None
    if camera.horizon_row_px is not None:
        horizon_row_px = camera.horizon_row_px * ctx.height_px / ctx.camera_spec.size_px[1]
    if horizon_row_px is None:
        return None
    focal = (ctx.width_px / 2) / math.tan(math.radians(camera.hfov_deg / 2))
    height = camera.height_m
    return lambda row: focal * height / max(row - horizon_row_px, 1e-3)


class TiltedProfiles:
    """Row means of a ROI sheared to each tilt angle, by precomputed gather indices."""

    def __init__(self, box: tuple[int, int, int, int], frame_height_px: int,
                 angles_deg: np.ndarray):
        x0, y0, x1, y1 = box
        cols = np.arange(x0, x1, COLUMN_STEP)
        offsets = (cols - (x0 + x1) / 2)[None, :] * np.tan(np.radians(angles_deg))[:, None]
        rows = np.arange(y0, y1)
        self.angles_deg = angles_deg
        # [angle, row, col] -> frame row; a positive angle lifts the line's right end
        self._rows = np.clip(np.rint(rows[None, :, None] - offsets[:, None, :]), 0,
                             frame_height_px - 1).astype(np.intp)
        self._cols = np.broadcast_to(cols[None, None, :], self._rows.shape)
        self._flat: tuple[int, np.ndarray] | None = None  # (frame width, flat pixel indices)

    def row_samples(self, gray: np.ndarray, angle_index: int, row: int) -> np.ndarray:
        """The gray values (0..1) along one ROI row at one tilt: one per sampled column."""
        return gray[self._rows[angle_index, row], self._cols[angle_index, row]] / 255.0

    def profiles(self, gray: np.ndarray) -> np.ndarray:
        """(angles, rows) profiles: row means, 0 = black, 1 = white."""
        width = gray.shape[1]
        if self._flat is None or self._flat[0] != width:  # one gather on the flat frame: ~3x
            self._flat = (width, self._rows * width + self._cols)  # faster than 2-D indexing
        picked = np.take(np.ascontiguousarray(gray).reshape(-1), self._flat[1])
        return picked.mean(axis=2, dtype=np.float32) / 255.0


MIN_PEAK_PX: Final = 1.0  # a peak narrower than a pixel is noise at any geometry


class StopLines(Processor):
    name: ClassVar[str] = "stoplines"
    version: ClassVar[int] = 7
    camera: ClassVar[str] = "scene"
    tables: ClassVar[tuple[str, ...]] = ("stopline_peaks", "stopline_crossings")
    defaults: ClassVar[dict[str, float]] = {
        "angle_min_deg": -4.0, "angle_max_deg": 8.0, "angle_step_deg": 1.0,
        "min_height": 0.5, "min_prominence": 0.17,
        "min_width_px": 2.5, "max_width_px": 12.0,  # at 1080p, scaled with the frame
        "min_line_m": 0.2, "max_line_m": 0.6,  # stop lines painted 8-24 in deep: with the
        # camera's geometry, the width limits at each row (`_width_limits_px`)
        "min_frames": 5, "min_travel_m": 1.0, "crossing_buffer_m": 1.0,
        "max_rise_px": 3.0,  # a tracked line may jitter up this much (at 1080p) between frames
        "max_gap_frames": 2,  # frames a chain may skip without a peak
        "max_angle_spread_deg": 3.0,  # a chain's tilt may vary this much
        "min_contrast": 0.04,  # a peak stands at least this far (0..1 of white) above its base
        "min_coverage": 0.4,  # ... across at least this share of the ROI's width
    }

    @classmethod
    def profile_inputs(cls, camera_spec: CameraSpec) -> dict[str, Any]:
        return {"size_px": camera_spec.size_px, "stopline_box_px": camera_spec.stopline_box_px,
                "geometry": asdict(camera_spec.geometry)}

    def __init__(self, ctx: DriveContext, overrides=None):
        super().__init__(ctx, overrides)
        p = self.params
        self.box = roi_box(ctx)
        self.scale = ctx.height_px / REFERENCE_HEIGHT_PX
        n = int(round((p["angle_max_deg"] - p["angle_min_deg"]) / p["angle_step_deg"])) + 1
        self._tilts = TiltedProfiles(self.box, ctx.height_px,
                                     np.linspace(p["angle_min_deg"], p["angle_max_deg"], n))
        self.peaks: list[dict[str, float]] = []
        camera = ctx.camera_spec.geometry
        # the horizon is estimated only where it is missing and the rest of the geometry is there
        wants_horizon = (camera.height_m is not None and camera.hfov_deg is not None
                         and camera.horizon_row_px is None)
        self._horizon = HorizonEstimator(self.box[3]) if wants_horizon else None
        self._bumper_m = camera.bumper_ahead_m

    def _to_go_m(self, ground, row_in_roi_px: float) -> float:
        """Travel from the frame a line was last seen at this ROI row until the front bumper is
        on it: its ground distance less the camera-to-bumper distance where the profile gives
        `bumper_ahead_m`; else the paper's `crossing_buffer_m` past the ROI's bottom, plus the
        ground between the line's row and that bottom (0 without the camera's geometry)."""
        y0, y1 = self.box[1], self.box[3]
        if ground is None:
            return self.params["crossing_buffer_m"]
        if self._bumper_m is not None:
            return max(ground(y0 + row_in_roi_px) - self._bumper_m, 0.0)
        return (max(ground(y0 + row_in_roi_px) - ground(float(y1)), 0.0)
                + self.params["crossing_buffer_m"])

    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        if self._horizon is not None:
            self._horizon.add(gray)
        profiles = self._tilts.profiles(gray)
        best = int(np.argmax(profiles.max(axis=1)))
        raw = profiles[best]
        p = self.params
        span = float(raw.max() - raw.min())
        if span < p["min_contrast"]:
            return
        profile = (raw - raw.min()) / span
        from scipy.signal import find_peaks  # ~2 s to import, so not at module import

        # the width limits depend on the row once the horizon is known (finish): any peak a
        # pixel wide or more is a candidate here
        rows, props = find_peaks(profile, height=p["min_height"],
                                 prominence=max(p["min_prominence"], p["min_contrast"] / span),
                                 width=(min(MIN_PEAK_PX, p["min_width_px"] * self.scale), None))
        for i, row in enumerate(rows):
            # the share of the ROI's width brighter than halfway up from the peak's base: a line
            # across the lane covers it, an arrow's stem or a letter a small part
            half_up = raw[row] - 0.5 * props["prominences"][i] * span
            coverage = float(np.mean(self._tilts.row_samples(gray, best, int(row)) > half_up))
            if coverage < p["min_coverage"]:
                continue
            self.peaks.append({"frame": index, "row_px": float(row),
                               "roi_height_px": float(len(profile)),
                               "angle_deg": float(self._tilts.angles_deg[best]),
                               "height": float(props["peak_heights"][i]),
                               "prominence": float(props["prominences"][i]),
                               "width_px": float(props["widths"][i])})

    def _width_limits_px(self, ground) -> tuple[np.ndarray, np.ndarray]:
        """Per ROI row, the narrowest and widest peak a stop line can make there: the paper's
        `min_width_px` and `max_width_px` (at 1080p), widened where the camera's geometry gives
        the ground under each row to the rows a `min_line_m` and a `max_line_m` deep line
        cover there (at least a pixel): near the hood a line spans more rows than the paper's
        camera saw (9 px at 540 rows on a 1.1 m high wide-angle mount), far up a ROI close
        under the horizon less (a 0.3 m line 15 m ahead: under a pixel)."""
        y0, y1 = self.box[1], self.box[3]
        p = self.params
        low = np.full(y1 - y0, p["min_width_px"] * self.scale)
        high = np.full(y1 - y0, p["max_width_px"] * self.scale)
        if ground is None:
            return low, high
        rows = np.arange(y0, y1, dtype=float)
        metres_per_row = np.maximum(np.abs(np.array([ground(r) - ground(r + 1.0) for r in rows])),
                                    1e-6)
        return (np.minimum(low, np.maximum(MIN_PEAK_PX, p["min_line_m"] / metres_per_row)),
                np.maximum(high, p["max_line_m"] / metres_per_row))

    def _sequences(self, peaks: list[dict[str, float]]) -> list[list[dict[str, float]]]:
        """Chains of peaks in consecutive frames (or across gaps of up to max_gap_frames) whose
        row does not move up."""
        by_frame: dict[int, list[dict[str, float]]] = {}
        for peak in peaks:
            by_frame.setdefault(int(peak["frame"]), []).append(peak)
        rise = self.params["max_rise_px"] * self.scale
        reach = 1 + int(self.params["max_gap_frames"])
        done, active = [], []
        for frame in sorted(by_frame):
            still = []
            candidates = sorted(by_frame[frame], key=lambda q: q["row_px"])
            for chain in active:
                last = chain[-1]
                if frame - last["frame"] > reach:
                    done.append(chain)
                    continue
                nxt = next((q for q in candidates if q["row_px"] >= last["row_px"] - rise), None)
                if nxt is None:
                    if frame - last["frame"] < reach:
                        still.append(chain)  # it may come back within the gap
                    else:
                        done.append(chain)
                    continue
                candidates.remove(nxt)
                chain.append(nxt)
                still.append(chain)
            active = still + [[q] for q in candidates]
        return done + active

    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        p, ctx = self.params, self.ctx
        dist = ctx.frame_dist_m
        half = (self.box[3] - self.box[1]) / 2
        ground = ground_distance(ctx, self._horizon.row_px() if self._horizon else None)
        low, high = self._width_limits_px(ground)
        at = [min(int(q["row_px"]), len(low) - 1) for q in self.peaks]
        peaks = [q for q, k in zip(self.peaks, at, strict=True)
                 if low[k] <= q["width_px"] <= high[k]]
        crossings = []
        for chain in sorted(self._sequences(peaks), key=lambda c: c[0]["frame"]):
            first, last = int(chain[0]["frame"]), int(chain[-1]["frame"])
            travel = float(dist[last] - dist[first]) if last < len(dist) else math.nan
            angles_deg = [q["angle_deg"] for q in chain]
            if (len(chain) < p["min_frames"] or not travel >= p["min_travel_m"]
                    or chain[0]["row_px"] >= half or chain[-1]["row_px"] < half
                    or max(angles_deg) - min(angles_deg) > p["max_angle_spread_deg"]):
                continue
            to_go_m = self._to_go_m(ground, chain[-1]["row_px"])
            beyond = np.flatnonzero(dist[last:] >= dist[last] + to_go_m)
            crossing = last + int(beyond[0]) if len(beyond) else len(dist) - 1
            crossings.append({"crossing_no": len(crossings) + 1, "first_frame": first,
                              "last_frame": last, "crossing_frame": crossing,
                              "crossing_ts_utc": utc(ctx.frame_ts_s[crossing]),
                              "crossing_dist_m": float(dist[crossing]), "n_frames": len(chain),
                              "travel_m": travel})
        return {"stopline_peaks": self.rows_table("stopline_peaks", peaks),
                "stopline_crossings": self.rows_table("stopline_crossings", crossings)}

