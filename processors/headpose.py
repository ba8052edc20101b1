"""Driver head pose [paper 4.6]: head crop, CLAHE, face box tracking, wide-range pose model.

Per cabin frame: the profile's `[cabin.head_crop]` box (the paper's 400x300 at 1280x720),
brought up to full exposure where it is dim (`exposed_lab`; ours, not the paper's), CLAHE on the L
channel of LAB (8x8 tiles, 256 bins; the paper's normalised clip limit 0.005 in OpenCV's
units, which count in multiples of the mean bin: 1 + 0.005 * 255), a face detector
inside the crop, and the pose model on a loose square around the face box. The box is tracked
by overlap; when the detector loses the face (the head turned away) the last box is carried,
else the whole crop is used, so the pose model still sees the head.

Yaw is relative to the driver's straight-ahead: the camera is offset from it, so the drive's
forward offset is the mode of raw yaw on frames driven at speed (drivers look ahead most of
the time) and `yaw_deg = yaw_raw_deg - yaw_offset_deg`.
"""

from __future__ import annotations

from typing import Any, ClassVar, Final

import cv2
import numpy as np
import pyarrow as pa

from drivelake.ingest.profile import CameraSpec
from drivelake.processors.base import DriveContext, Processor, profile_box
from drivelake.processors.faces import FaceBox, FaceDetector, build_face_detector
from drivelake.processors.pose_models import PoseModel, build_pose_model

PAPER_CLIP_LIMIT: Final = 0.005  # MATLAB adapthisteq's normalised ClipLimit
CLAHE_CLIP: Final = 1.0 + PAPER_CLIP_LIMIT * 255
CLAHE_TILES: Final = (8, 8)
TRACK_MIN_IOU: Final = 0.1
OFFSET_BIN_DEG: Final = 1.0
OFFSET_SMOOTH_DEG: Final = 5.0
OFFSET_SEARCH_DEG: Final = 60.0  # the forward offset is looked for within this of the camera
# a face seen within this of the camera's axis is centred on the head: its square is the anchor
ANCHOR_FRONTAL_DEG: Final = 30.0
ANCHOR_FRAMES: Final = 15  # the anchor is the median of the last this many frontal squares
# head pose estimates per second at most: a head scan (a 90 deg turn in ~0.5 s) keeps its shape
# and peak at 15 a second, and the frames between are interpolated; a 30 fps cabin costs half
RATE_HZ: Final = 15.0
# the face detector's input at most this long: a 400x300 head crop of a 720p cabin (faces of
# ~100 px) is shrunk by 0.64, which cuts the detector's cost by ~2.5x
FACE_MAX_SIDE_PX: Final = 256
# fast voluntary head turns peak at several hundred degrees a second: two estimates further
# apart than this allows hold a misreading (often the back of the head read as the other
# side, a jump of 200+ deg in a fifteenth of a second), not a turn
MAX_HEAD_YAW_RATE_DPS: Final = 1000.0
MAX_FLIP_S: Final = 1.0  # a misread stretch lasting this long at most is dropped
# a head square read (the face lost) with the yaw this spread out is no reading: WHENet's score
# is its yaw probability within +-6 deg of the peak; on four `hard` cohorts all 12 `tracked`
# estimates under 0.1 were 20-90 deg off (median 48-58), `face` ones under 0.15 within 6
MIN_TRACKED_SCORE: Final = 0.1
# a head-square reading across the front from the face readings around it is a misread
# (`same_side_as_faces`) where they lie this far from the front and this close in time: a scan
# to 112 deg lost the face for 1.2 s
SIDE_DEG: Final = 20.0
SIDE_RUN_MAX_S: Final = 2.0
# ... and the face readings around it lie at least this far on their side: nearer the front
# a reading's side is within its own noise (a dusk driver looking ahead read -5..+8 deg)
SIDE_FACE_DEG: Final = 10.0
# a dim head crop (a dusk cabin without an infrared illuminator) is scaled up until this
# percentile of its lightness reaches full scale, by at most `max_exposure_gain`: CLAHE at the
# paper's clip limit leaves a dim face dim, and the pose model reads a dim face turned away as
# nearer the camera (on a dusk cohort a head 27 deg from the camera read 17)
EXPOSURE_PERCENTILE: Final = 99.0
MAX_EXPOSURE_GAIN: Final = 8.0


def exposed_lab(bgr: np.ndarray, max_gain: float) -> np.ndarray:
    """LAB of the crop scaled up so that its EXPOSURE_PERCENTILE-th lightness (L) reaches 255,
    by at most `max_gain`; never scaled down (1 leaves it as it is). The crop is converted a
    second time only where it was scaled."""
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB)
    if max_gain <= 1.0:
        return lab
    high = float(np.percentile(lab[..., 0], EXPOSURE_PERCENTILE))
    gain = min(255.0 / max(high, 1.0), max_gain)
    return cv2.cvtColor(cv2.convertScaleAbs(bgr, alpha=gain), cv2.COLOR_BGR2LAB) \
        if gain > 1.0 else lab


def enhance(bgr: np.ndarray, clahe: cv2.CLAHE, max_gain: float = 1.0) -> np.ndarray:
    """Exposure (`exposed_lab`), then CLAHE on the L channel of LAB, back to BGR."""
    lab = exposed_lab(bgr, max_gain)
    lab[..., 0] = clahe.apply(np.ascontiguousarray(lab[..., 0]))
    return cv2.cvtColor(lab, cv2.COLOR_LAB2BGR)


def iou(a: FaceBox, b: FaceBox) -> float:
    ix = max(0.0, min(a.x1_px, b.x1_px) - max(a.x0_px, b.x0_px))
    iy = max(0.0, min(a.y1_px, b.y1_px) - max(a.y0_px, b.y0_px))
    inter = ix * iy
    union = a.width_px * a.height_px + b.width_px * b.height_px - inter
    return inter / union if union > 0 else 0.0


def pick_face(faces: list[FaceBox], last: FaceBox | None) -> FaceBox | None:
    """The detection that continues the track (best overlap with the last box), else the best."""
    if not faces:
        return None
    if last is not None:
        best = max(faces, key=lambda f: iou(f, last))
        if iou(best, last) >= TRACK_MIN_IOU:
            return best
    return faces[0]


def square_box(box: FaceBox, scale: float, width_px: int,
               height_px: int) -> tuple[int, int, int, int]:
    """A square of `scale` times the face box's longer side on its centre, clipped.

    Loose square crops are what wide-range pose models are trained on: the ears and hair
    carry the yaw once the face has turned away.
    """
    cx, cy = (box.x0_px + box.x1_px) / 2, (box.y0_px + box.y1_px) / 2
    half = max(box.width_px, box.height_px) * scale / 2
    return (max(0, int(cx - half)), max(0, int(cy - half)),
            min(width_px, int(cx + half)), min(height_px, int(cy + half)))


def forward_offset_deg(yaw_raw_deg: np.ndarray, speed_mps: np.ndarray, min_speed_mps: float,
                       min_frames: int) -> float:
    """Mode of raw yaw while driving at speed (all frames if too few are), 0 if none."""
    at_speed = yaw_raw_deg[(speed_mps >= min_speed_mps) & np.isfinite(yaw_raw_deg)]
    sample = at_speed if at_speed.size >= min_frames else yaw_raw_deg[np.isfinite(yaw_raw_deg)]
    sample = sample[np.abs(sample) <= OFFSET_SEARCH_DEG]
    if sample.size == 0:
        return 0.0
    edges = np.arange(-OFFSET_SEARCH_DEG, OFFSET_SEARCH_DEG + OFFSET_BIN_DEG, OFFSET_BIN_DEG)
    counts, _ = np.histogram(sample, edges)
    width = int(OFFSET_SMOOTH_DEG / OFFSET_BIN_DEG)
    smooth = np.convolve(counts, np.ones(width), mode="same")
    peak = int(smooth.argmax())
    in_peak = sample[np.abs(sample - (edges[peak] + OFFSET_BIN_DEG / 2)) <= OFFSET_SMOOTH_DEG]
    return float(np.median(in_peak))


class HeadTracker:
    """Face box in crop pixels across frames: detected (`face`), else carried from the last
    detection (`tracked`), else the whole crop (`crop`: no face seen yet)."""

    def __init__(self, detector: FaceDetector, crop_w_px: int, crop_h_px: int):
        self.detector = detector
        self.last: FaceBox | None = None
        self.whole = FaceBox(0.0, 0.0, float(crop_w_px), float(crop_h_px), 0.0)

    def box(self, crop_bgr: np.ndarray) -> tuple[FaceBox, str]:
        found = pick_face(self.detector.detect(crop_bgr), self.last)
        if found is not None:
            self.last = found
            return found, "face"
        return (self.last, "tracked") if self.last is not None else (self.whole, "crop")


class HeadposeEstimator:
    """One frame's pose from the cabin image: what the processor and `drivelake headpose` run."""

    def __init__(self, params: dict[str, Any], crop: tuple[int, int, int, int]):
        self.crop = crop
        self.clahe = cv2.createCLAHE(clipLimit=float(params["clahe_clip_limit"]),
                                     tileGridSize=CLAHE_TILES)
        detector = build_face_detector(str(params["face_backend"]),
                                       str(params["face_model_path"]) or None,
                                       float(params["min_face_score"]),
                                       int(params["face_class_id"]),
                                       int(params["face_max_side_px"]))
        self.tracker = HeadTracker(detector, crop[2] - crop[0], crop[3] - crop[1])
        self.pose: PoseModel = build_pose_model(str(params["pose_backend"]),
                                                str(params["pose_model_path"]) or None)
        self.box_scale = float(params["box_scale"])
        self.max_exposure_gain = float(params["max_exposure_gain"])
        self.yaw_sign = float(params["yaw_sign"])
        self._frontal: list[tuple[int, int, int, int]] = []
        self._last_yaw_raw_deg: float | None = None

    def _square(self, face: FaceBox, source: str, crop_w_px: int,
                crop_h_px: int) -> tuple[int, int, int, int]:
        """The pose model's square: around the face box while the face is seen; once it is
        lost (`tracked`), the anchored head square instead of the last face box.

        A face box slides toward the side the head turns to and narrows to a profile before
        the detector loses it; the head itself stays where it was. The square taken while
        the face was frontal to the camera (the median of the last few) keeps the whole head,
        ears, hair and the back of the neck, in the pose model's view through a wide scan.
        """
        square = square_box(face, self.box_scale, crop_w_px, crop_h_px)
        last = self._last_yaw_raw_deg
        if source == "face" and last is not None and abs(last) <= ANCHOR_FRONTAL_DEG:
            self._frontal = [*self._frontal[-(ANCHOR_FRAMES - 1):], square]
        if source == "tracked" and self._frontal:
            return tuple(int(v) for v in np.median(np.array(self._frontal), axis=0))
        return square

    def estimate(self, bgr: np.ndarray) -> dict[str, Any]:
        """The pose, or no angle at all (`crop`: no face seen yet, e.g. an empty seat): a pose
        model shown a seat answers some angle, and that would be a fabricated one."""
        x0, y0, x1, y1 = self.crop
        crop = enhance(bgr[y0:y1, x0:x1], self.clahe, self.max_exposure_gain)
        face, source = self.tracker.box(crop)
        bx0, by0, bx1, by1 = self._square(face, source, x1 - x0, y1 - y0)
        box = {"x0_px": float(x0 + bx0), "y0_px": float(y0 + by0),
               "x1_px": float(x0 + bx1), "y1_px": float(y0 + by1),
               "face_found": source == "face", "pose_source": source}
        if source == "crop":
            return {"yaw_raw_deg": None, "pitch_deg": None, "roll_deg": None, "score": None,
                    **box}
        pose = self.pose.estimate(crop[by0:by1, bx0:bx1])
        self._last_yaw_raw_deg = self.yaw_sign * pose.yaw_deg
        return {"yaw_raw_deg": self.yaw_sign * pose.yaw_deg, "pitch_deg": pose.pitch_deg,
                "roll_deg": pose.roll_deg, "score": pose.score, **box}


class Headpose(Processor):
    name: ClassVar[str] = "headpose"
    version: ClassVar[int] = 10
    camera: ClassVar[str] = "cabin"
    tables: ClassVar[tuple[str, ...]] = ("headpose",)
    needs_colour: ClassVar[bool] = True
    defaults: ClassVar[dict[str, Any]] = {
        "pose_backend": "whenet", "pose_model_path": "", "face_backend": "centerface",
        "face_model_path": "", "face_class_id": 0,
        "face_max_side_px": FACE_MAX_SIDE_PX,
        "min_face_score": 0.5, "clahe_clip_limit": CLAHE_CLIP,
        "max_exposure_gain": MAX_EXPOSURE_GAIN, "box_scale": 1.5,
        "smooth_frames": 5, "max_yaw_deg": 135.0, "yaw_sign": 1.0, "every_n_frames": 1,
        "rate_hz": RATE_HZ, "offset_min_speed_mps": 8.0, "offset_min_frames": 30}

    @classmethod
    def profile_inputs(cls, camera_spec: CameraSpec) -> dict[str, Any]:
        return {"size_px": camera_spec.size_px, "head_crop_box_px": camera_spec.head_crop_box_px}

    def __init__(self, ctx: DriveContext, overrides=None):
        super().__init__(ctx, overrides)
        self.estimator = HeadposeEstimator(self.params, profile_box(ctx, "head_crop"))
        self.rows: list[dict[str, Any]] = []

    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        if bgr is None or not self.wants_colour(index):
            return
        self.rows.append({"frame": index, **self.estimator.estimate(bgr)})

    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        if self.rows:
            frames = np.array([r["frame"] for r in self.rows])
            raw = np.array([r["yaw_raw_deg"] for r in self.rows], dtype=np.float64)
            speed = self.ctx.frame_speed_mps[np.clip(frames, 0, len(self.ctx.frame_speed_mps) - 1)]
            offset = forward_offset_deg(raw, np.nan_to_num(speed, nan=0.0),
                                        float(self.params["offset_min_speed_mps"]),
                                        int(self.params["offset_min_frames"]))
            driver = driver_yaw_deg(self.rows, frames / self.ctx.fps, offset,
                                    estimates_in(int(self.params["smooth_frames"]),
                                                 self.step_frames))
            limit = float(self.params["max_yaw_deg"])
            for row, yaw in zip(self.rows, driver, strict=True):
                row["yaw_offset_deg"] = offset
                # beyond what a driver's head turns, the model misread the back of the head
                row["yaw_deg"] = float(yaw) if np.isfinite(yaw) and abs(yaw) <= limit else None
        rows = interpolated(self.rows, self.step_frames, self.ctx.fps)
        return {"headpose": self.rows_table("headpose", rows)}


def driver_yaw_deg(rows: list[dict[str, Any]], t_s: np.ndarray, offset_deg: float,
                   window: int) -> np.ndarray:
    """The driver's yaw per estimate (NaN: none), before the +-max_yaw_deg limit: the model's
    raw yaw with unsure head-square readings left out (`tracked`, score < MIN_TRACKED_SCORE,
    or across the front from the face readings around them: `same_side_as_faces`),
    median-tracked over `window` estimates, less the forward offset, misread stretches removed
    (`flips_removed`)."""
    raw = np.array([np.nan if r["yaw_raw_deg"] is None
                    or (r["pose_source"] == "tracked" and r["score"] is not None
                        and r["score"] < MIN_TRACKED_SCORE) else r["yaw_raw_deg"]
                    for r in rows], dtype=np.float64)
    face = np.array([r["pose_source"] == "face" for r in rows])
    raw[~same_side_as_faces(t_s, wrap_deg(raw - offset_deg), face)] = np.nan
    return flips_removed(t_s, wrap_deg(median_track_deg(raw, window) - offset_deg))


def same_side_as_faces(t_s: np.ndarray, yaw_deg: np.ndarray, face: np.ndarray) -> np.ndarray:
    """False for the head-square readings (the face lost) that lie beyond SIDE_DEG on the other
    side of the front from the face readings just before and after them, both beyond
    SIDE_FACE_DEG on one side and at most SIDE_RUN_MAX_S apart: a head that turned across would
    have shown its face at the front. With the face lost at -67 deg, a right scan to -86 was
    read +61, +6, +86 and back at -56 a quarter of a second later, which split it in two (seed
    10404); at dusk, with the face lost at -14, a right scan to -93 was read +34..+102 for a
    second until the face came back at -21 (seed 11011; until headpose v9 face readings had to
    lie beyond SIDE_DEG too, and that one stood)."""
    keep = np.ones(len(yaw_deg), bool)
    faces = np.flatnonzero(face & np.isfinite(yaw_deg))
    for a, b in zip(faces[:-1], faces[1:], strict=True):
        side = np.sign(yaw_deg[a])
        if (b - a < 2 or t_s[b] - t_s[a] > SIDE_RUN_MAX_S or side != np.sign(yaw_deg[b])
                or min(abs(yaw_deg[a]), abs(yaw_deg[b])) < SIDE_FACE_DEG):
            continue
        run = yaw_deg[a + 1:b]
        keep[a + 1:b] = (np.sign(run) != -side) | (np.abs(run) <= SIDE_DEG)
    return keep


def median_track_deg(yaw_deg: np.ndarray, window: int) -> np.ndarray:
    """Yaw per estimated frame with single-frame flips removed: the running median over
    `window` frames (centred, odd; 1 = unchanged) within each run of frames that have an angle
    (NaN breaks a run and stays NaN). Each window's angles are taken relative to their
    circular mean, so a window across the +-180 seam is a median of neighbours, not of
    opposites.

    A head scan is smooth at 30 fps (a 90 deg turn takes ~0.5 s), so a median over 5 frames
    keeps its shape and peak while a frame the model reads 180 deg off, or a momentary
    glasses glare, is outvoted.
    """
    out = np.asarray(yaw_deg, np.float64).copy()
    half = max(window, 1) // 2
    if half == 0:
        return out
    finite = np.isfinite(out)
    edges = np.flatnonzero(np.diff(np.r_[False, finite, False].astype(int)))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        padded = np.radians(np.pad(out[start:stop], half, constant_values=np.nan))
        windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
        centre = np.arctan2(np.nanmean(np.sin(windows), axis=1),
                            np.nanmean(np.cos(windows), axis=1))[:, None]
        relative = np.angle(np.exp(1j * (windows - centre)))
        out[start:stop] = np.degrees(np.angle(np.exp(
            1j * (np.nanmedian(relative, axis=1) + centre[:, 0]))))
    return out


def flips_removed(t_s: np.ndarray, yaw_deg: np.ndarray) -> np.ndarray:
    """Yaw per estimate with misread stretches removed (NaN). A stretch is a run of estimates
    between jumps no head could make (MAX_HEAD_YAW_RATE_DPS, the front way round: a head does
    not turn through its back). One lasting MAX_FLIP_S at most goes where the estimates kept
    just before and after it could be joined by a turn and it could not be joined to one of
    them; the shortest go first, so a misread of two parts goes part by part. Past 90 deg the
    model reads the back of the head now and then as the other side: -119 deg, then +118 for
    two estimates, then -103 a fifteenth of a second later split one right scan into two (seed
    9090); with the face lost at dusk a right scan read -19, then +101 falling to +34 and rising
    past +135 for 0.6 s, then +53 once, then -17 (seed 9696)."""
    out = np.asarray(yaw_deg, np.float64).copy()
    seen = np.flatnonzero(np.isfinite(out))
    yaw, t = out[seen], t_s[seen]

    def turnable(i: int, j: int) -> bool:
        return abs(yaw[j] - yaw[i]) <= MAX_HEAD_YAW_RATE_DPS * max(t[j] - t[i], 1e-9)

    cuts = [0, *(k + 1 for k in range(len(seen) - 1) if not turnable(k, k + 1)), len(seen)]
    stretches = sorted(zip(cuts[1:-2], cuts[2:-1], strict=True),
                       key=lambda span: t[span[1] - 1] - t[span[0]])
    kept = np.ones(len(seen), bool)
    removed = True
    while removed:
        removed = False
        for first, end in stretches:
            if not kept[first] or t[end - 1] - t[first] > MAX_FLIP_S:
                continue
            before = np.flatnonzero(kept[:first])
            after = first + np.flatnonzero(kept[first:])
            after = after[after >= end]
            if not len(before) or not len(after):
                continue
            b, a = before[-1], after[0]
            if turnable(b, a) and not (turnable(b, first) and turnable(end - 1, a)):
                kept[first:end] = False
                removed = True
    out[seen[~kept]] = np.nan
    return out


def estimates_in(window_frames: int, step_frames: int) -> int:
    """The median track's window in estimates (odd) that spans about `window_frames` video
    frames when every `step_frames`-th frame is estimated."""
    return max(1, round(window_frames / step_frames)) | 1


def wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


INTERPOLATED: Final = ("yaw_deg", "yaw_raw_deg", "pitch_deg", "roll_deg", "x0_px", "y0_px",
                       "x1_px", "y1_px")


def interpolated(rows: list[dict[str, Any]], every_n: int, fps: float) -> list[dict[str, Any]]:
    """The estimated rows with the frames skipped between them (`every_n_frames` > 1) filled in
    where both neighbours saw the head (`face` or `tracked` with an angle, at most every_n
    frames apart) and the head could have turned from one yaw to the other in between
    (MAX_HEAD_YAW_RATE_DPS): the driver's yaw, pitch and roll linearly (a head does not turn
    through its back: +130 to -130 deg is no turn at all), the model's raw yaw along the
    shorter way round, the box linearly; `pose_source` 'interpolated', no score. Frames next to
    a `crop` estimate (no head seen) stay without a row."""
    out: list[dict[str, Any]] = []
    for a, b in zip(rows, rows[1:], strict=False):
        out.append(a)
        gap = int(b["frame"]) - int(a["frame"])
        if (gap > every_n or "crop" in (a["pose_source"], b["pose_source"])
                or a["yaw_deg"] is None or b["yaw_deg"] is None
                or abs(b["yaw_deg"] - a["yaw_deg"]) > MAX_HEAD_YAW_RATE_DPS * gap / fps):
            continue
        for k in range(1, gap):
            t = k / gap
            row = {**a, "frame": int(a["frame"]) + k, "score": None, "face_found": False,
                   "pose_source": "interpolated"}
            for key in INTERPOLATED:
                step = b[key] - a[key]
                if key == "yaw_raw_deg":
                    step = wrap_deg(step)
                    row[key] = wrap_deg(a[key] + t * step)
                else:
                    row[key] = a[key] + t * step
            out.append(row)
    return out + rows[-1:]
