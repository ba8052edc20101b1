"""Traffic objects in one image or video with the configured detector (`drivelake detect`)."""

from __future__ import annotations

import tomllib
from collections.abc import Iterator
from pathlib import Path

import cv2

from media.video import is_image, iter_frames
from processors.objects import Objects, detector_for


def detector_from_profile(profile: str | Path | None):
    """The detector the profile's `[processors.objects]` configures (default: packaged SSD)."""
    overrides = {}
    if profile:
        data = tomllib.loads(Path(profile).read_text())
        overrides = (data.get("processors") or {}).get("objects", {})
    try:
        return detector_for(Objects.merged_params(overrides))
    except ValueError as exc:
        raise ValueError(f"{profile}: {exc}") from None


def detect_file(path: str | Path, profile: str | Path | None = None,
                every_n: int = 1) -> Iterator[dict[str, object]]:
    """One record per (every Nth) frame: `frame` and `detections`."""
    detector = detector_from_profile(profile)
    path = Path(path)
    if is_image(path):
        image = cv2.imread(str(path))
        if image is None:
            raise ValueError(f"{path}: cannot read as an image")
        yield {"frame": 0, "detections": [d.as_row() for d in detector.detect(image)]}
        return
    for frame in iter_frames([path]):
        if frame.index % every_n == 0:
            yield {"frame": frame.index,
                   "detections": [d.as_row() for d in detector.detect(frame.bgr())]}
