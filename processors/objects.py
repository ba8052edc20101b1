"""Traffic objects [paper 4.4]: a COCO detector on scene frames -> the `objects` table.

The default detector ships inside a registry package and runs offline (SSD-MobileNet-v2 in
OpenCV DNN); `[processors.objects] backend = "yolo"` with `model_path` plugs in a user's
Ultralytics ONNX export. `every_n_frames` thins the frames (stored on each row; the signage
rule then counts each detection frame N times, and a sign leaves the view N frames after it
was last seen), `upper_crop = 1` adds a pass on the upper-central part of the
frame for small, distant traffic lights, `upper_tiles = N` instead adds N overlapping tiles
across the upper 60% (small stop signs at the right edge too).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pyarrow as pa

from drivelake.processors.base import DriveContext, Processor
from drivelake.processors.detectors import Detector, build_detector


class Objects(Processor):
    name: ClassVar[str] = "objects"
    version: ClassVar[int] = 2
    camera: ClassVar[str] = "scene"
    tables: ClassVar[tuple[str, ...]] = ("objects",)
    needs_colour: ClassVar[bool] = True
    defaults: ClassVar[dict[str, Any]] = {"backend": "ssd", "model_path": "", "min_score": 0.3,
                                          "every_n_frames": 1, "upper_crop": 0, "upper_tiles": 0}

    def __init__(self, ctx: DriveContext, overrides=None):
        super().__init__(ctx, overrides)
        self.detector = detector_for(self.params)
        self.rows: list[dict[str, object]] = []

    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        if bgr is None or index % int(self.params["every_n_frames"]):
            return
        for n, det in enumerate(self.detector.detect(bgr)):
            self.rows.append({"frame": index, "det_no": n, **det.as_row(),
                              "detector": self.detector.name,
                              "every_n_frames": int(self.params["every_n_frames"])})

    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        return {"objects": self.rows_table("objects", self.rows)}


def detector_for(params: dict[str, Any]) -> Detector:
    """The detector that merged `objects` parameters describe."""
    return build_detector(str(params["backend"]), str(params["model_path"]) or None,
                          float(params["min_score"]), bool(params["upper_crop"]),
                          int(params["upper_tiles"]))
