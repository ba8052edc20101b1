"""Wide-range head-pose models on a face crop: WHENet (default) or a rotation-matrix ONNX.

Every model answers yaw, pitch, roll in degrees with the project's convention (yaw positive to
the driver's left, pitch positive up) and a score in [0, 1].

- `whenet`: the converted WHENet graph (`drivelake models fetch`); angles are the softmax
  expectations over its bins (yaw 120 x 3 deg over -180..180, pitch/roll 66 x 3 deg over
  -99..99), yaw sign flipped to ours. The score is the yaw probability within +-2 bins
  (+-6 deg) of the most likely bin: near 1 for a confident, single-peaked answer, low for a
  head the model cannot read.
- `rotation`: a user's ONNX giving an (N, 3, 3) rotation matrix, such as a 6DRepNet360 export;
  its score is 1 (it has none). Both take 224x224 RGB with ImageNet normalisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Protocol

import cv2
import numpy as np

from drivelake.processors.model_cache import ModelError, cpu_session, require, whenet_onnx_path

INPUT_PX: Final = 224
IMAGENET_MEAN: Final = np.array([0.485, 0.456, 0.406], np.float32)
IMAGENET_STD: Final = np.array([0.229, 0.224, 0.225], np.float32)
BIN_DEG: Final = 3.0
YAW_BINS: Final = 120
TILT_BINS: Final = 66
SCORE_HALF_BINS: Final = 2


@dataclass(frozen=True)
class Pose:
    yaw_deg: float
    pitch_deg: float
    roll_deg: float
    score: float


class PoseModel(Protocol):
    name: str

    def estimate(self, face_bgr: np.ndarray) -> Pose: ...


def model_input(face_bgr: np.ndarray) -> np.ndarray:
    """A BGR face crop -> (1, 3, 224, 224) float32, RGB, ImageNet-normalised."""
    rgb = cv2.cvtColor(cv2.resize(face_bgr, (INPUT_PX, INPUT_PX), interpolation=cv2.INTER_AREA),
                       cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0
    return ((rgb - IMAGENET_MEAN) / IMAGENET_STD).transpose(2, 0, 1)[None]


def onnx_session(path: Path, what: str):
    require(path, what)
    try:
        return cpu_session(path)
    except Exception as exc:
        raise ModelError(f"{path}: not a usable {what} ({exc})") from exc


def _softmax(logits: np.ndarray) -> np.ndarray:
    e = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


def bins_to_deg(probs: np.ndarray, half_range_deg: float) -> float:
    """Expectation over bins of BIN_DEG starting at -half_range_deg."""
    return float((probs * np.arange(probs.shape[-1])).sum() * BIN_DEG - half_range_deg)


class Whenet:
    name = "whenet"

    def __init__(self, model_path: str | Path | None = None):
        path = Path(model_path) if model_path else whenet_onnx_path()
        self.session = onnx_session(path, "WHENet head-pose model")
        outs = [o.shape[-1] for o in self.session.get_outputs()]
        if outs != [YAW_BINS, TILT_BINS, TILT_BINS]:
            raise ModelError(f"{path}: outputs of {outs} bins, WHENet has "
                             f"{[YAW_BINS, TILT_BINS, TILT_BINS]}")

    def estimate(self, face_bgr: np.ndarray) -> Pose:
        yaw_l, pitch_l, roll_l = self.session.run(None, {"image": model_input(face_bgr)})
        yaw_p = _softmax(yaw_l[0])
        top = int(yaw_p.argmax())
        near = [(top + k) % YAW_BINS for k in range(-SCORE_HALF_BINS, SCORE_HALF_BINS + 1)]
        # WHENet's yaw grows as the face turns toward image left, i.e. to the subject's right
        # when they face the camera: flipped to the project's + = driver's left
        return Pose(-bins_to_deg(yaw_p, 180.0), bins_to_deg(_softmax(pitch_l[0]), 99.0),
                    bins_to_deg(_softmax(roll_l[0]), 99.0), float(yaw_p[near].sum()))


def euler_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees of R = Ry(yaw) Rx(pitch) Rz(roll), yaw over the full circle.

    Camera axes x right, y down, z out of the image toward the driver; a head turned to the
    driver's left (image right) has positive yaw; a raised chin positive pitch.
    """
    pitch = math.asin(max(-1.0, min(1.0, -r[1, 2])))
    yaw = math.atan2(r[0, 2], r[2, 2])
    roll = math.atan2(r[1, 0], r[1, 1])
    return math.degrees(yaw), -math.degrees(pitch), math.degrees(roll)


class RotationOnnx:
    name = "rotation"

    def __init__(self, model_path: str | Path | None):
        if not model_path:
            raise ModelError("[processors.headpose] pose_backend = 'rotation' needs "
                             "pose_model_path (an ONNX giving an (N, 3, 3) rotation matrix)")
        self.session = onnx_session(Path(model_path), "rotation-matrix head-pose model")
        self.input_name = self.session.get_inputs()[0].name

    def estimate(self, face_bgr: np.ndarray) -> Pose:
        (r,) = self.session.run(None, {self.input_name: model_input(face_bgr)})[:1]
        yaw, pitch, roll = euler_from_matrix(np.asarray(r, np.float64).reshape(-1, 3, 3)[0])
        return Pose(yaw, pitch, roll, 1.0)


def build_pose_model(backend: str, model_path: str | None) -> PoseModel:
    if backend == "whenet":
        return Whenet(model_path or None)
    if backend == "rotation":
        return RotationOnnx(model_path)
    raise ModelError(f"[processors.headpose] pose_backend {backend!r} unknown: "
                     f"whenet | rotation")
