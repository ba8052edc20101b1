"""YOLOX (Megvii) ONNX exports: the grid output decoded to COCO boxes in frame pixels.

The export takes a BGR 0-255 image letterboxed at the top-left with grey 114, no scaling, and
gives (1, N, 5 + 80): per anchor point of the stride-8, 16 and 32 grids, raw centre offsets and
log sizes, then objectness and the 80 class scores (already through a sigmoid). A box's score
is objectness times its best class score.

The network is convolutional, so where the export allows it (checked once on load) its input
size is made free and an image is letterboxed only to the next multiple of 32 past its resized
self: a 16:9 frame at 416 px is 416x256, not 416x416 with 38% grey, and costs 0.6 of the
square pass (12.3 against 20.6 ms on one core; a tile of the upper 60% 0.85).
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np

from drivelake.processors.detectors import (
    MIN_SCORE,
    N_COCO,
    YOLO_IDS,
    Detection,
    letterbox_canvas,
    nms,
)
from drivelake.processors.model_cache import ModelError, cpu_session, require, symbolic_dims

STRIDES: Final = (8, 16, 32)
PACKAGED: Final = Path(__file__).with_name("models") / "yolox_nano.onnx"  # see models/SOURCE.md
PACKAGED_SHA256: Final = "695e750a5d5754bb5a8d5325643b59282191a7e7a564e435a415fd3c578eab14"


def anchor_grid(height_px: int, width_px: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each output row's grid cell (x, y) and its stride, in the export's row order, for an
    input of `height_px` x `width_px` (square if no width)."""
    width_px = height_px if width_px is None else width_px
    cells, strides = [], []
    for stride in STRIDES:
        ny, nx = height_px // stride, width_px // stride
        yy, xx = np.mgrid[0:ny, 0:nx]
        cells.append(np.stack([xx.ravel(), yy.ravel()], axis=1))
        strides.append(np.full(ny * nx, stride))
    return np.concatenate(cells).astype(np.float32), np.concatenate(strides).astype(np.float32)


def _any_size_session(path: Path, input_px: int):
    """A session on the export with its input size made free, or None where the graph cannot
    take another size (e.g. shapes baked into a reshape): probed on one input half as tall."""
    import onnx

    try:
        model = onnx.load(str(path))
        symbolic_dims(model.graph.input[0], [1, 3, "H", "W"])
        symbolic_dims(model.graph.output[0], [1, "N", 5 + N_COCO])
        session = cpu_session(model.SerializeToString())
        h_px = max(1, input_px // 2 // max(STRIDES)) * max(STRIDES)  # any size but the export's
        out = session.run(None, {session.get_inputs()[0].name:
                                 np.zeros((1, 3, h_px, input_px), np.float32)})[0]
    except Exception:  # onnx and onnxruntime raise their own types for a graph they refuse
        return None
    return session if out.shape == (1, len(anchor_grid(h_px, input_px)[0]), 5 + N_COCO) else None


def decode_yolox(pred: np.ndarray, cells: np.ndarray, strides: np.ndarray,
                 min_score: float) -> list[tuple[int, float, np.ndarray]]:
    """(class id, score, [cx, cy, w, h] in input pixels) of rows scoring >= min_score."""
    scores_all = pred[:, 5:] * pred[:, 4:5]
    cls_ids = scores_all.argmax(axis=1)
    scores = scores_all[np.arange(len(pred)), cls_ids]
    keep = np.flatnonzero(scores >= min_score)
    s = strides[keep, None]
    centres = (pred[keep, :2] + cells[keep]) * s
    sizes = np.exp(np.minimum(pred[keep, 2:4], 10.0)) * s
    return [(int(c), float(sc), np.concatenate([xy, wh])) for c, sc, xy, wh in
            zip(cls_ids[keep], scores[keep], centres, sizes, strict=True)]


class YoloxOnnx:
    """A YOLOX COCO export (e.g. YOLOX-Nano at 416 px) as the traffic-object detector."""

    def __init__(self, model_path: str | Path = PACKAGED, min_score: float = MIN_SCORE):
        path = require(Path(model_path), "YOLOX model")
        try:
            self._session = cpu_session(path)
        except Exception as exc:  # onnxruntime raises its own types for a file it cannot parse
            raise ModelError(f"{path}: not a usable ONNX model ({exc})") from exc
        shape = self._session.get_inputs()[0].shape
        out = self._session.get_outputs()[0].shape
        if len(shape) != 4 or not isinstance(shape[2], int) or shape[2] != shape[3]:
            raise ModelError(f"{path}: YOLOX needs a square fixed-size image input, got {shape}")
        self.input_px = int(shape[2])
        square = anchor_grid(self.input_px)
        if len(out) != 3 or out[1] != len(square[0]) or out[2] != 5 + N_COCO:
            raise ModelError(f"{path}: output {out} is not the YOLOX layout "
                             f"[1, {len(square[0])}, {5 + N_COCO}] for {self.input_px} px input")
        any_size = _any_size_session(path, self.input_px)
        self._session = any_size or self._session
        self._multiple = max(STRIDES) if any_size is not None else 0
        self._grids = {(self.input_px, self.input_px): square}  # per input (height, width)
        self._input = self._session.get_inputs()[0].name
        self.name = f"yolox-onnx:{path.name}"
        self.min_score = min_score

    def detect(self, bgr: np.ndarray) -> list[Detection]:
        canvas, scale, _ = letterbox_canvas(bgr, self.input_px, centred=False,
                                            multiple=self._multiple)
        blob = np.ascontiguousarray(canvas.transpose(2, 0, 1)[None], dtype=np.float32)
        pred = self._session.run(None, {self._input: blob})[0][0]
        size = canvas.shape[:2]
        if size not in self._grids:
            self._grids[size] = anchor_grid(*size)
        found = []
        for cls_id, score, (cx, cy, w, h) in decode_yolox(pred, *self._grids[size],
                                                           self.min_score):
            if cls_id in YOLO_IDS:
                found.append(Detection(YOLO_IDS[cls_id], score, (cx - w / 2) / scale,
                                       (cy - h / 2) / scale, (cx + w / 2) / scale,
                                       (cy + h / 2) / scale))
        return nms(found)
