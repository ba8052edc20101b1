"""Traffic objects [paper 4.4]: a COCO detector on scene frames -> the `objects` table.

The default detector is YOLOX-Nano, shipped in the repository with its licence
(`processors/models/SOURCE.md`); `backend = "ssd"` selects SSD-MobileNet-v2 from a registry
package (OpenCV DNN), `backend = "yolo"` with `model_path` a user's Ultralytics ONNX export and
`backend = "yolox"` with `model_path` another YOLOX export. `every_n_frames` thins the frames,
and `rate_hz` thins them further on faster cameras (the step used is stored on each row; the
signage rule then counts each detection frame N times, and a sign leaves the view N frames
after it was last seen), `upper_crop = 1` adds a pass on the upper-central part of the frame
for small, distant traffic lights, `upper_tiles = N` instead adds N overlapping tiles across
the upper 60% (small stop signs at the right edge too).

With `dehaze = 1` (the default) each frame the detector looks at first has its veil lifted
where one lies over the whole frame (`dehaze`: sun glare on the windscreen washes signal heads
out against the sky), and the light state is read from that frame too.

Every frame's detections are cleaned (`detection_filters.clean`): clipped, one box per
vehicle, none on the ego mask. The mask is the profile's `[scene.ego_mask]` and overlay boxes; where
the profile gives no hood row, the hood is estimated from the drive's own frames
(`hood.HoodRows`) and detections on it are dropped when the drive's windows are done. Each
traffic light's state (red, amber, green, unknown) is read from its lit lamp (`light_state`).
Vehicles, people, cyclists and traffic-light heads are tracked across the drive's frames
(`tracks`) into `object_tracks`; each detection row carries its `track_no`. From version 13 the
signage rule counts only the light boxes on a track.
"""

from __future__ import annotations

from typing import Any, ClassVar, Final

import numpy as np
import pyarrow as pa

from drivelake.ingest.profile import CameraSpec
from drivelake.processors.base import DriveContext, Processor
from drivelake.processors.dehaze import dehazed
from drivelake.processors.detection_filters import MASKED_SHARE, Cleaned, EgoMask
from drivelake.processors.detectors import MIN_SCORE, Detection, Detector, build_detector
from drivelake.processors.hood import HoodRows
from drivelake.processors.light_state import light_state, red_carried
from drivelake.processors.tracks import track_rows

# detection passes per second (every 3rd frame at 30 fps, every 2nd at 15, every frame at 10
# and slower): the near signal head's last sighting times the pass of the stop line, and at
# 5 a second a 30 fps cohort's straight visits through lights lost Dice 0.89 -> 0.76; at 15
# fps every 3rd frame (5 a second) counted unique vehicles within +-1 on 74% of 47 visits of
# four cohorts, every 2nd on 79% (docs/performance.md)
RATE_HZ: Final = 10.0


class Objects(Processor):
    name: ClassVar[str] = "objects"
    version: ClassVar[int] = 13
    camera: ClassVar[str] = "scene"
    tables: ClassVar[tuple[str, ...]] = ("objects", "object_tracks")
    needs_colour: ClassVar[bool] = True
    # chosen on measures (docs/performance.md): YOLOX-Nano with 3 upper tiles about 10 times a
    # second finds more signal heads than the SSD with its upper crop on every 3rd frame, at
    # under half its cost; tracks bridge the frames between
    defaults: ClassVar[dict[str, Any]] = {
        "backend": "yolox", "model_path": "", "min_score": MIN_SCORE, "every_n_frames": 1,
        "rate_hz": RATE_HZ, "upper_crop": 0, "upper_tiles": 3, "estimate_hood": 1, "dehaze": 1}

    @classmethod
    def profile_inputs(cls, camera_spec: CameraSpec) -> dict[str, Any]:
        """The ego mask: the profile's `[scene.ego_mask]` and the overlay's boxes."""
        return {"size_px": camera_spec.size_px, "ego_mask": camera_spec.ego_mask,
                "overlay_boxes": overlay_boxes(camera_spec)}

    def __init__(self, ctx: DriveContext, overrides=None):
        super().__init__(ctx, overrides)
        self.mask = profile_mask(ctx.camera_spec, ctx.width_px, ctx.height_px)
        self.detector = Cleaned(detector_for(self.params), self.mask)
        self.hood = (HoodRows(ctx.fps) if self.mask.hood_row_px is None
                     and self.params["estimate_hood"] else None)
        self.rows: list[dict[str, object]] = []

    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        if self.hood is not None:
            self.hood.add(index, gray)
        if bgr is None or not self.wants_colour(index):
            return
        if self.params["dehaze"]:
            bgr = dehazed(bgr)
        for n, det in enumerate(self.detector.detect(bgr)):
            state = (light_state(bgr, (det.x0_px, det.y0_px, det.x1_px, det.y1_px))
                     if det.cls == "traffic light" else None)
            self.rows.append({"frame": index, "det_no": n, **det.as_row(), "light_state": state,
                              "detector": self.detector.name,
                              "every_n_frames": self.step_frames})

    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        hood_row = self.hood.hood_row_px() if self.hood is not None else None
        rows = self.rows if hood_row is None else off_the_hood(self.rows, hood_row)
        rows = red_carried(rows, self.step_frames)
        tracks, track_of = track_rows(rows, self.ctx.fps, self.ctx.width_px, self.step_frames)
        rows = [{**row, "track_no": track_of.get(i)} for i, row in enumerate(rows)]
        return {"objects": self.rows_table("objects", rows),
                "object_tracks": self.rows_table("object_tracks", tracks)}


def off_the_hood(rows: list[dict[str, object]], hood_row_px: float) -> list[dict[str, object]]:
    """The detection rows less those lying mostly on the hood, renumbered per frame."""
    mask = EgoMask(hood_row_px)
    kept: list[dict[str, object]] = []
    for row in rows:
        det = Detection(str(row["class"]), float(row["score"]), float(row["x0_px"]),
                        float(row["y0_px"]), float(row["x1_px"]), float(row["y1_px"]))
        if mask.share(det) < MASKED_SHARE:
            same_frame = kept and kept[-1]["frame"] == row["frame"]
            kept.append({**row, "det_no": int(kept[-1]["det_no"]) + 1 if same_frame else 0})
    return kept


def overlay_boxes(camera: CameraSpec) -> list[tuple[float, float, float, float]]:
    """The burned-in overlay's boxes (profile pixels): part of the ego mask."""
    overlay = camera.overlay
    if overlay is None:
        return []
    return list(overlay.boxes().values())


def profile_mask(camera: CameraSpec, width_px: int, height_px: int) -> EgoMask:
    """The profile's ego mask and overlay boxes in a video's pixels."""
    spec = camera.ego_mask
    boxes = [*(spec.boxes_px if spec else ()), *overlay_boxes(camera)]
    hood = None
    if spec is not None and spec.hood_row_px is not None:
        hood = spec.hood_row_px * height_px / camera.size_px[1]
    return EgoMask(hood, tuple(camera.scale_box(b, width_px, height_px) for b in boxes))


def detector_for(params: dict[str, Any]) -> Detector:
    """The detector that merged `objects` parameters describe."""
    return build_detector(str(params["backend"]), str(params["model_path"]) or None,
                          float(params["min_score"]), bool(params["upper_crop"]),
                          int(params["upper_tiles"]))
