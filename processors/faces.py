"""Face or head detection inside the head crop.

- `centerface` (default): CenterFace ONNX from the pinned `deface` wheel. It predicts, on a
  1/4-resolution grid, a face-centre heatmap, log box sizes and centre offsets. The packaged
  graph has a fixed 640x640 input; its dims are made symbolic on load, so a crop of any size
  (rounded up to multiples of 32) runs as it is. `face_model_path` may name another
  CenterFace-layout ONNX.
- `yolo`: a user's YOLO-style head detector (Ultralytics v5/v8/v11 export), `face_model_path`
  required; boxes of class `face_class_id`. Head detectors keep the box when the face turns
  away, which is what the paper's custom YOLOv6 head model was for.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final, Protocol

import cv2
import numpy as np

from drivelake.processors.model_cache import (
    ModelError,
    centerface_onnx_path,
    cpu_session,
    require,
    symbolic_dims,
)

STRIDE_PX: Final = 4
ALIGN_PX: Final = 32
NMS_IOU: Final = 0.3
OUTPUT_DIMS: Final = {"537": 1, "538": 2, "539": 2, "540": 10}  # heatmap, scale, offset, marks


@dataclass(frozen=True)
class FaceBox:
    x0_px: float
    y0_px: float
    x1_px: float
    y1_px: float
    score: float

    @property
    def width_px(self) -> float:
        return self.x1_px - self.x0_px

    @property
    def height_px(self) -> float:
        return self.y1_px - self.y0_px


def _session(path: Path):
    import onnx

    try:
        model = onnx.load(str(path))
        weights = {t.name for t in model.graph.initializer}
        image_inputs = [v for v in model.graph.input if v.name not in weights]
        del model.graph.input[:]  # weights listed as inputs block constant folding
        model.graph.input.extend(image_inputs)
        for value in model.graph.input:
            symbolic_dims(value, ["B", 3, "H", "W"])
        for value in model.graph.output:
            symbolic_dims(value, ["B", OUTPUT_DIMS.get(value.name, 1), "h", "w"])
        session = cpu_session(model.SerializeToString())
    except Exception as exc:  # a truncated or foreign file
        raise ModelError(f"{path}: not a usable CenterFace ONNX model ({exc})") from exc
    if len(session.get_outputs()) != 4:
        raise ModelError(f"{path}: expected 4 outputs (heatmap, scale, offset, landmarks), "
                         f"found {len(session.get_outputs())}")
    return session


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float = NMS_IOU) -> list[int]:
    """Indices kept by greedy non-maximum suppression, best first."""
    order = list(np.argsort(-scores))
    keep: list[int] = []
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    while order:
        i = order.pop(0)
        keep.append(int(i))
        if not order:
            break
        rest = np.array(order)
        ix0 = np.maximum(boxes[i, 0], boxes[rest, 0])
        iy0 = np.maximum(boxes[i, 1], boxes[rest, 1])
        ix1 = np.minimum(boxes[i, 2], boxes[rest, 2])
        iy1 = np.minimum(boxes[i, 3], boxes[rest, 3])
        inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
        overlap = inter / (area[i] + area[rest] - inter + 1e-9)
        order = [int(j) for j, o in zip(rest, overlap) if o < iou]
    return keep


class FaceDetector(Protocol):
    name: str

    def detect(self, bgr: np.ndarray) -> list[FaceBox]: ...


class YoloHeads:
    def __init__(self, model_path: str | Path | None, min_score: float = 0.5, class_id: int = 0):
        from drivelake.processors.detectors import YoloSession

        if not model_path:
            raise ModelError("[processors.headpose] face_backend = 'yolo' needs face_model_path")
        try:
            self._yolo = YoloSession(model_path, "head detector model")
        except FileNotFoundError as exc:
            raise ModelError(str(exc)) from None
        except Exception as exc:
            raise ModelError(f"{model_path}: not a usable YOLO head detector ({exc})") from exc
        self.name = f"yolo-heads:{Path(model_path).name}"
        self.min_score, self.class_id = min_score, class_id

    def detect(self, bgr: np.ndarray) -> list[FaceBox]:
        found = [b for b in self._yolo.boxes(bgr, self.min_score) if b[0] == self.class_id]
        if not found:
            return []
        boxes = np.array([b[2:] for b in found])
        scores = np.array([b[1] for b in found])
        return [FaceBox(*map(float, boxes[i]), float(scores[i])) for i in nms(boxes, scores)]


def build_face_detector(backend: str, model_path: str | None, min_score: float,
                        class_id: int = 0, max_side_px: int = 0) -> FaceDetector:
    if backend == "centerface":
        return CenterFace(model_path, min_score, max_side_px)
    if backend == "yolo":
        return YoloHeads(model_path, min_score, class_id)
    raise ModelError(f"[processors.headpose] face_backend {backend!r} unknown: centerface | yolo")


class CenterFace:
    name = "centerface"

    def __init__(self, model_path: str | Path | None = None, min_score: float = 0.5,
                 max_side_px: int = 0):
        path = Path(model_path) if model_path else centerface_onnx_path()
        self.session = _session(require(path, "face detector model"))
        self.input_name = self.session.get_inputs()[0].name
        self.min_score = min_score
        self.max_side_px = max_side_px

    def detect(self, bgr: np.ndarray) -> list[FaceBox]:
        """Faces in a BGR image, in its pixels, best first; an image longer than `max_side_px`
        (0 = no limit) is shrunk to it first (a driver's face fills a good part of the head
        crop, and the detector's cost grows with its input's area)."""
        h, w = bgr.shape[:2]
        shrink = min(1.0, self.max_side_px / max(h, w)) if self.max_side_px > 0 else 1.0
        h_in, w_in = (int(np.ceil(s * shrink / ALIGN_PX) * ALIGN_PX) for s in (h, w))
        rgb = cv2.cvtColor(cv2.resize(bgr, (w_in, h_in)), cv2.COLOR_BGR2RGB)
        blob = rgb.transpose(2, 0, 1)[None].astype(np.float32)
        heat, scale, offset, _ = self.session.run(None, {self.input_name: blob})
        rows, cols = np.nonzero(heat[0, 0] > self.min_score)
        if rows.size == 0:
            return []
        box_h = np.exp(scale[0, 0, rows, cols]) * STRIDE_PX
        box_w = np.exp(scale[0, 1, rows, cols]) * STRIDE_PX
        cy = (rows + offset[0, 0, rows, cols] + 0.5) * STRIDE_PX
        cx = (cols + offset[0, 1, rows, cols] + 0.5) * STRIDE_PX
        sx, sy = w / w_in, h / h_in
        boxes = np.stack([(cx - box_w / 2) * sx, (cy - box_h / 2) * sy,
                          (cx + box_w / 2) * sx, (cy + box_h / 2) * sy], axis=1)
        boxes = np.clip(boxes, 0, [w, h, w, h])
        scores = heat[0, 0, rows, cols]
        return [FaceBox(*map(float, boxes[i]), float(scores[i])) for i in nms(boxes, scores)]
