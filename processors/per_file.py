"""One image or video through a processor's models: `drivelake detect` and `drivelake headpose`.

A researcher checks a model on their own footage before ingesting months of it.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from drivelake.ingest.profile import Profile, load_profile
from drivelake.media.video import is_image, iter_frames
from drivelake.processors.detection_filters import Cleaned
from drivelake.processors.headpose import Headpose, HeadposeEstimator
from drivelake.processors.objects import Objects, detector_for, profile_mask


def _profile(path: str | Path | None) -> Profile | None:
    """The profile at `path` (it needs no time zone or overlay here), or None."""
    return load_profile(path, for_ingest=False) if path else None


def detector_from_profile(profile: str | Path | None, width_px: int, height_px: int):
    """The detector the profile's `[processors.objects]` configures, its detections cleaned
    with the profile's ego mask (the hood is not estimated from one file)."""
    parsed = _profile(profile)
    detector = detector_for(Objects.merged_params(parsed.overrides("objects") if parsed
                                                  else None))
    if parsed is None:
        return Cleaned(detector)
    return Cleaned(detector, profile_mask(parsed.camera("scene"), width_px, height_px))


def _frames(path: Path, every_n: int) -> Iterator[tuple[int, np.ndarray]]:
    """(frame number, BGR) of an image, or of every Nth frame of a video."""
    if is_image(path):
        image = cv2.imread(str(path))
        if image is None:
            raise ValueError(f"{path}: cannot read as an image")
        yield 0, image
        return
    for frame in iter_frames([path]):
        if frame.index % every_n == 0:
            yield frame.index, frame.bgr()


def headpose_file(path: str | Path, profile: str | Path | None = None,
                  every_n: int = 1) -> Iterator[dict[str, object]]:
    """One record per (every Nth) frame: `frame`, `yaw_deg`, `pitch_deg`, `roll_deg`, `score`,
    the head box and whether the face was found. The crop is the profile's `[cabin.head_crop]`,
    else the whole frame; yaw is as the model sees it (no per-drive forward offset)."""
    path = Path(path)
    parsed = _profile(profile)
    params = Headpose.merged_params(parsed.overrides("headpose") if parsed else None)
    cabin = parsed.cameras.get("cabin") if parsed else None
    estimator = None
    for index, bgr in _frames(path, every_n):
        if estimator is None:
            h, w = bgr.shape[:2]
            crop = (0, 0, w, h)
            if cabin is not None and cabin.head_crop_box_px is not None:
                try:
                    crop = cabin.box("head_crop", "cabin", w, h)
                except ValueError as exc:
                    raise ValueError(f"{profile}: {exc}") from None
            estimator = HeadposeEstimator(params, crop)
        est = estimator.estimate(bgr)
        yaw = est.pop("yaw_raw_deg")
        yield {"frame": index, "yaw_deg": None if yaw is None else round(yaw, 2),
               **{k: round(v, 2) if isinstance(v, float) else v for k, v in est.items()}}


def detect_file(path: str | Path, profile: str | Path | None = None,
                every_n: int = 1) -> Iterator[dict[str, object]]:
    """One record per (every Nth) frame: `frame` and `detections`."""
    detector = None
    for index, bgr in _frames(Path(path), every_n):
        if detector is None:
            detector = detector_from_profile(profile, bgr.shape[1], bgr.shape[0])
        yield {"frame": index, "detections": [d.as_row() for d in detector.detect(bgr)]}
