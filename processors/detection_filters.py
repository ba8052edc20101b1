"""Detections a study can count: clipped to the frame, one box per vehicle, none on the ego.

A COCO detector on dashcam frames reports the same vehicle twice (a car box and a truck box,
or a box nested in a larger one), boxes reaching past the frame, and the ego's own hood as a
car. `clean()` removes those, in this order:

1. boxes clipped to the frame; a box narrower or shorter than 2 px after clipping is dropped;
2. boxes covering more than 70 % of the frame are dropped (no road user fills a dashcam view);
3. the ego mask: a box with half its area or more on the hood (rows below `hood_row_px`) or on
   a fixed overlay band is dropped; so is a vehicle box that has the ego's shape (touching the
   bottom edge, wider than 40 % of the frame, its top in the lowest 40 %: a road user that close
   would rise well above the horizon);
4. one vehicle, one box: among car, bus and truck (class-agnostic), a box overlapping a
   better-scoring one by IoU > 0.45, or lying inside it (80 % of its area) while at least a
   quarter of its size, is the same vehicle and is dropped. A much smaller box inside a large
   one is a farther vehicle seen past it and stays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from drivelake.processors.detectors import Detection, Detector

VEHICLE_CLASSES: Final = frozenset({"car", "bus", "truck"})
MIN_SIDE_PX: Final = 2.0
MAX_FRAME_SHARE: Final = 0.7
MASKED_SHARE: Final = 0.5
VEHICLE_IOU: Final = 0.45
NESTED_SHARE: Final = 0.8  # of the smaller box inside the larger
NESTED_MIN_SIZE: Final = 0.25  # smaller / larger area: a same-vehicle double, not a far car
EGO_MIN_WIDTH: Final = 0.4  # of the frame width
EGO_TOP_BELOW: Final = 0.6  # of the frame height
EGO_BOTTOM_WITHIN: Final = 0.03  # of the frame height from the bottom edge

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class EgoMask:
    """What of the frame is the ego vehicle or burned in, in this video's pixels."""

    hood_row_px: float | None = None  # rows at and below this are the hood
    boxes_px: tuple[Box, ...] = ()  # fixed overlay bands

    def share(self, d: Detection) -> float:
        """The share of the detection's area that lies on the hood or an overlay band
        (where bands overlap each other or the hood, the larger share counts)."""
        area = _area((d.x0_px, d.y0_px, d.x1_px, d.y1_px))
        if area <= 0:
            return 1.0
        parts = [_overlap((d.x0_px, d.y0_px, d.x1_px, d.y1_px), b) for b in self.boxes_px]
        if self.hood_row_px is not None:
            parts.append(max(0.0, d.y1_px - max(d.y0_px, self.hood_row_px))
                         * (d.x1_px - d.x0_px))
        return max(parts, default=0.0) / area


def _area(b: Box) -> float:
    return max(0.0, b[2] - b[0]) * max(0.0, b[3] - b[1])


def _overlap(a: Box, b: Box) -> float:
    return _area((max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])))


def _box(d: Detection) -> Box:
    return d.x0_px, d.y0_px, d.x1_px, d.y1_px


def clip(d: Detection, width_px: int, height_px: int) -> Detection:
    return Detection(d.cls, d.score, float(np.clip(d.x0_px, 0, width_px)),
                     float(np.clip(d.y0_px, 0, height_px)), float(np.clip(d.x1_px, 0, width_px)),
                     float(np.clip(d.y1_px, 0, height_px)))


def looks_like_ego(d: Detection, width_px: int, height_px: int) -> bool:
    """A vehicle box with the shape the ego's own hood gives (see the module note)."""
    return (d.cls in VEHICLE_CLASSES and d.y1_px >= height_px * (1 - EGO_BOTTOM_WITHIN)
            and d.x1_px - d.x0_px > EGO_MIN_WIDTH * width_px
            and d.y0_px >= EGO_TOP_BELOW * height_px)


def same_vehicle(a: Detection, b: Detection) -> bool:
    """Whether two vehicle boxes are one vehicle (see the module note)."""
    inter = _overlap(_box(a), _box(b))
    area_a, area_b = _area(_box(a)), _area(_box(b))
    union = area_a + area_b - inter
    if union > 0 and inter / union > VEHICLE_IOU:
        return True
    small, large = sorted((area_a, area_b))
    return small > 0 and inter / small >= NESTED_SHARE and small / large >= NESTED_MIN_SIZE


def clean(detections: list[Detection], width_px: int, height_px: int,
          mask: EgoMask = EgoMask()) -> list[Detection]:
    """The detections with doubles, ego boxes and off-frame parts removed, best score first."""
    frame_area = float(width_px * height_px)
    kept: list[Detection] = []
    for d in sorted(detections, key=lambda d: -d.score):
        d = clip(d, width_px, height_px)
        if min(d.x1_px - d.x0_px, d.y1_px - d.y0_px) < MIN_SIDE_PX:
            continue
        if _area(_box(d)) > MAX_FRAME_SHARE * frame_area or looks_like_ego(d, width_px, height_px):
            continue
        if mask.share(d) >= MASKED_SHARE:
            continue
        if d.cls in VEHICLE_CLASSES and any(k.cls in VEHICLE_CLASSES and same_vehicle(d, k)
                                            for k in kept):
            continue
        kept.append(d)
    return kept


class Cleaned:
    """A detector whose detections go through `clean()` with a fixed ego mask."""

    def __init__(self, inner: Detector, mask: EgoMask = EgoMask()):
        self.inner, self.mask, self.name = inner, mask, inner.name

    def detect(self, bgr: np.ndarray) -> list[Detection]:
        h, w = bgr.shape[:2]
        return clean(self.inner.detect(bgr), w, h, self.mask)
