"""WHENet Keras weights (.h5) -> an ONNX graph, with h5py and onnx only (no TensorFlow).

WHENet (Zhou & Gregson 2020) is EfficientNet-B0 without its top, global average pooling, and
three dense heads: yaw logits over 120 bins of 3 deg (-180..180), pitch and roll over 66 bins
of 3 deg (-99..99). The .h5 holds weights only, in the Keras model's layer order; the graph is
the standard B0 block table below, and each weight tensor is checked against the shape that
table implies. Batch norms (eps 1e-3) are folded into the convolution before them; every
convolution pads like TensorFlow's 'same' (the extra row/column at the end).

ONNX input `image`: float32 NCHW RGB, already ImageNet-normalised, 224x224.
Outputs: `yaw_logits` (N,120), `pitch_logits` (N,66), `roll_logits` (N,66).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Final, NamedTuple

import h5py
import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

BN_EPS: Final = 1e-3
OPSET: Final = 17
INPUT_PX: Final = 224


class Stage(NamedTuple):
    kernel: int
    repeats: int
    out_ch: int
    expand: int
    stride: int


# EfficientNet-B0 (Tan & Le 2019), squeeze-excite ratio 0.25 of the block's input channels
B0_STAGES: Final = (Stage(3, 1, 16, 1, 1), Stage(3, 2, 24, 6, 2), Stage(5, 2, 40, 6, 2),
                    Stage(3, 3, 80, 6, 2), Stage(5, 3, 112, 6, 1), Stage(5, 4, 192, 6, 2),
                    Stage(3, 1, 320, 6, 1))
STEM_CH: Final = 32
TOP_CH: Final = 1280
SE_RATIO: Final = 0.25
HEADS: Final = (("yaw_new", "yaw_logits", 120), ("pitch_new", "pitch_logits", 66),
                ("roll_new", "roll_logits", 66))


class _Weights:
    """The .h5's weight-bearing layers in order, handed out one at a time with shape checks."""

    def __init__(self, path: Path):
        with h5py.File(path, "r") as f:
            if "layer_names" not in f.attrs:
                raise ValueError(f"{path}: not a Keras weights file (no layer_names)")
            self._layers = []
            for raw in f.attrs["layer_names"]:
                name = raw.decode() if isinstance(raw, bytes) else raw
                group = f[name]
                names = [w.decode() if isinstance(w, bytes) else w
                         for w in group.attrs["weight_names"]]
                if names:
                    self._layers.append((name, [np.asarray(group[w], np.float32) for w in names]))
        self._next = 0
        self.path = path

    def take(self, kind: str, *shapes: tuple[int, ...]) -> list[np.ndarray]:
        name, arrays = self._layers[self._next]
        self._next += 1
        got = tuple(a.shape for a in arrays)
        if not name.startswith(kind) or got != shapes:
            raise ValueError(f"{self.path}: layer {name} has weights {got}; "
                             f"the B0 graph expects {kind} {shapes}")
        return arrays

    def done(self) -> None:
        if self._next != len(self._layers):
            raise ValueError(f"{self.path}: {len(self._layers) - self._next} weight layers "
                             f"left over after the B0 graph")


class _Graph:
    """Accumulates ONNX nodes and initialisers under fresh tensor names."""

    def __init__(self) -> None:
        self.nodes: list[onnx.NodeProto] = []
        self.inits: list[onnx.TensorProto] = []
        self._n = 0

    def _name(self, stem: str) -> str:
        self._n += 1
        return f"{stem}_{self._n}"

    def const(self, array: np.ndarray, stem: str) -> str:
        name = self._name(stem)
        self.inits.append(numpy_helper.from_array(np.ascontiguousarray(array, np.float32), name))
        return name

    def op(self, op_type: str, inputs: list[str], stem: str, **attrs) -> str:
        out = self._name(stem)
        self.nodes.append(helper.make_node(op_type, inputs, [out], **attrs))
        return out

    def swish(self, x: str) -> str:
        return self.op("Mul", [x, self.op("Sigmoid", [x], "sig")], "swish")

    def conv(self, x: str, kernel: np.ndarray, bias: np.ndarray, stride: int = 1,
             group: int = 1) -> str:
        """kernel in ONNX layout (out, in/group, kh, kw); TF 'same' padding."""
        return self.op("Conv", [x, self.const(kernel, "w"), self.const(bias, "b")], "conv",
                       strides=[stride, stride], group=group, auto_pad="SAME_UPPER",
                       kernel_shape=list(kernel.shape[2:]))


def _fold_bn(kernel_oihw: np.ndarray, bn: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    gamma, beta, mean, var = bn
    scale = gamma / np.sqrt(var + BN_EPS)
    return kernel_oihw * scale[:, None, None, None], beta - mean * scale


def _conv_bn(g: _Graph, w: _Weights, x: str, k: int, c_in: int, c_out: int,
             stride: int = 1) -> str:
    (kernel,) = w.take("conv2d", (k, k, c_in, c_out))
    bn = w.take("batch_normalization", *[(c_out,)] * 4)
    return g.conv(x, *_fold_bn(kernel.transpose(3, 2, 0, 1), bn), stride=stride)


def _block(g: _Graph, w: _Weights, x: str, c_in: int, stage: Stage, stride: int) -> str:
    c_mid = c_in * stage.expand
    h = x
    if stage.expand != 1:
        h = g.swish(_conv_bn(g, w, h, 1, c_in, c_mid))
    (dw,) = w.take("depthwise_conv2d", (stage.kernel, stage.kernel, c_mid, 1))
    bn = w.take("batch_normalization", *[(c_mid,)] * 4)
    h = g.swish(g.conv(h, *_fold_bn(dw.transpose(2, 3, 0, 1), bn), stride=stride, group=c_mid))
    c_se = max(1, int(c_in * SE_RATIO))
    se = g.op("GlobalAveragePool", [h], "squeeze")
    k_r, b_r = w.take("conv2d", (1, 1, c_mid, c_se), (c_se,))
    se = g.swish(g.conv(se, k_r.transpose(3, 2, 0, 1), b_r))
    k_e, b_e = w.take("conv2d", (1, 1, c_se, c_mid), (c_mid,))
    se = g.op("Sigmoid", [g.conv(se, k_e.transpose(3, 2, 0, 1), b_e)], "excite")
    h = g.op("Mul", [h, se], "se")
    h = _conv_bn(g, w, h, 1, c_mid, stage.out_ch)
    if stride == 1 and c_in == stage.out_ch:
        h = g.op("Add", [h, x], "skip")  # drop-connect is identity at inference
    return h


def _blocks(stages: tuple[Stage, ...]) -> Iterator[tuple[int, Stage, int]]:
    c_in = STEM_CH
    for stage in stages:
        for i in range(stage.repeats):
            yield c_in, stage, stage.stride if i == 0 else 1
            c_in = stage.out_ch


def convert(h5_path: Path, onnx_path: Path) -> Path:
    """Write the ONNX graph of the WHENet weights at h5_path; returns onnx_path."""
    w = _Weights(Path(h5_path))
    g = _Graph()
    x = g.swish(_conv_bn(g, w, "image", 3, 3, STEM_CH, stride=2))
    for c_in, stage, stride in _blocks(B0_STAGES):
        x = _block(g, w, x, c_in, stage, stride)
    x = g.swish(_conv_bn(g, w, x, 1, B0_STAGES[-1].out_ch, TOP_CH))
    pooled = g.op("Flatten", [g.op("GlobalAveragePool", [x], "gap")], "features")
    outputs = []
    for layer, out_name, n_bins in HEADS:
        kernel, bias = w.take(layer, (TOP_CH, n_bins), (n_bins,))
        g.nodes.append(helper.make_node(
            "Gemm", [pooled, g.const(kernel, "fc"), g.const(bias, "fcb")], [out_name]))
        outputs.append(helper.make_tensor_value_info(out_name, TensorProto.FLOAT, ["N", n_bins]))
    w.done()
    graph = helper.make_graph(
        g.nodes, "whenet",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", 3, INPUT_PX, INPUT_PX])],
        outputs, g.inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="drivelake.whenet_convert")
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx_path = Path(onnx_path)
    part = onnx_path.with_name(f".{onnx_path.name}.tmp")
    part.write_bytes(model.SerializeToString())
    part.replace(onnx_path)
    return onnx_path
