"""The converted WHENet ONNX graph reproduces the original Keras model's outputs."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from drivelake.processors.model_cache import WHENET_H5, cached_path, sha256_of, whenet_onnx_path
from drivelake.processors.pose_models import model_input
from tests.conftest import need_models

VECTORS = Path(__file__).resolve().parents[1] / "data" / "whenet"


def _run(onnx_path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    import onnxruntime as ort

    ref = np.load(VECTORS / "reference.npz")
    session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    # the reference fed plain 224x224 PNGs: model_input's resize is then the identity
    batch = np.concatenate([model_input(cv2.imread(str(VECTORS / n))) for n in ref["names"]])
    return ref, session.run(None, {"image": batch})


def test_converted_graph_matches_the_original_keras_outputs():
    need_models()
    ref, out = _run(whenet_onnx_path())
    for name, got in zip(("yaw_logits", "pitch_logits", "roll_logits"), out):
        assert got.shape == ref[name].shape
        np.testing.assert_allclose(got, ref[name], atol=1e-4, rtol=0)


def test_conversion_from_the_h5_is_reproducible(tmp_path):
    need_models()
    h5 = cached_path(WHENET_H5, ".h5")
    if not h5.is_file():
        pytest.skip(f"{h5} absent")
    from drivelake.processors.whenet_convert import convert

    again = convert(h5, tmp_path / "whenet.onnx")
    assert sha256_of(again) == sha256_of(whenet_onnx_path())


def test_a_weights_file_of_another_architecture_is_refused(tmp_path):
    import h5py

    from drivelake.processors.whenet_convert import convert

    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        f.attrs["layer_names"] = [b"conv2d_1"]
        g = f.create_group("conv2d_1")
        g.attrs["weight_names"] = [b"conv2d_1/kernel:0"]
        g["conv2d_1/kernel:0"] = np.zeros((5, 5, 3, 16), np.float32)
    with pytest.raises(ValueError, match="bad.h5: layer conv2d_1"):
        convert(bad, tmp_path / "bad.onnx")
