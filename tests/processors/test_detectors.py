"""Object detectors: the packaged SSD on real frames; YOLO ONNX decoding on a tiny built graph."""

from __future__ import annotations

import cv2
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from drivelake.processors.detectors import (
    Detection,
    SsdMobileNet,
    YoloOnnx,
    decode_yolo,
    letterbox,
    nms,
)
from tests.conftest import NEXTBASE_JPG, REALDATA, need_real


def _constant_model(path, output: np.ndarray, input_px: int = 64) -> None:
    """An ONNX graph with an image input whose output is a fixed YOLO-layout tensor."""
    const = helper.make_node("Constant", [], ["out"],
                             value=numpy_helper.from_array(output.astype(np.float32)))
    graph = helper.make_graph(
        [const], "yolo_stub",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, input_px, input_px])],
        [helper.make_tensor_value_info("out", TensorProto.FLOAT, list(output.shape))])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 9
    onnx.save(model, path)


def test_v8_layout_boxes_map_back_through_the_letterbox(tmp_path):
    out = np.zeros((1, 84, 3))
    out[0, :4, 0] = [32, 32, 16, 8]  # cx, cy, w, h in the 64x64 input
    out[0, 4 + 11, 0] = 0.9  # stop sign
    out[0, :4, 1] = [10, 10, 4, 4]
    out[0, 4 + 2, 1] = 0.1  # a car under the score threshold
    out[0, :4, 2] = [50, 40, 6, 6]
    out[0, 4 + 14, 2] = 0.95  # a bird: not a traffic class
    _constant_model(tmp_path / "v8.onnx", out)
    detector = YoloOnnx(tmp_path / "v8.onnx", min_score=0.3)
    [det] = detector.detect(np.zeros((64, 128, 3), np.uint8))  # scale 0.5, pad_y 16
    assert det.cls == "stop sign" and det.score == pytest.approx(0.9)
    assert (det.x0_px, det.y0_px, det.x1_px, det.y1_px) == pytest.approx((48, 24, 80, 40))


def test_v5_layout_multiplies_objectness():
    pred = np.zeros((1, 2, 85))
    pred[0, 0, :5] = [20, 20, 10, 10, 0.5]
    pred[0, 0, 5 + 9] = 0.8  # traffic light, 0.4 after objectness
    pred[0, 1, :5] = [40, 40, 10, 10, 0.2]
    pred[0, 1, 5 + 0] = 0.9  # person, 0.18: dropped
    [(cls_id, score, box)] = decode_yolo(pred, 0.3)
    assert cls_id == 9 and score == pytest.approx(0.4) and list(box) == [20, 20, 10, 10]


def test_letterbox_pads_the_short_side_evenly():
    blob, scale, pad = letterbox(np.zeros((100, 200, 3), np.uint8), 64)
    assert blob.shape == (1, 3, 64, 64) and scale == pytest.approx(0.32) and pad == (0, 16)


def test_a_model_of_any_input_size_gets_a_16_9_frame_without_the_square_grey():
    """A 1920x1080 frame at 416 px: 416x234, padded to 416x256 (multiples of 32), not 416x416;
    the packaged YOLOX takes such inputs and finds the same cars on Udacity's 16:9 frames as on
    the square canvas (the same classes, IoU >= 0.95, scores within 0.03)."""
    from drivelake.media.video import iter_frames
    from drivelake.processors.detectors import letterbox_canvas
    from drivelake.processors.model_cache import cpu_session
    from drivelake.processors.tracks import iou_matrix
    from drivelake.processors.yolox import PACKAGED, YoloxOnnx

    canvas, scale, pad = letterbox_canvas(np.zeros((1080, 1920, 3), np.uint8), 416,
                                          centred=False, multiple=32)
    assert canvas.shape == (256, 416, 3) and scale == pytest.approx(416 / 1920) and pad == (0, 0)
    assert (canvas[234:] == 114).all() and (canvas[:234] == 0).all()
    any_size, square = YoloxOnnx(PACKAGED), YoloxOnnx(PACKAGED)
    square._session, square._multiple = cpu_session(PACKAGED), 0  # the export as shipped
    clip = need_real(REALDATA / "udacity-vehicle-detection/test_video.mp4")  # 1280x720
    for frame in (f.bgr() for f in iter_frames([clip]) if f.index in (0, 10, 20, 30)):
        found = [sorted(y.detect(frame), key=lambda d: d.x0_px) for y in (any_size, square)]
        assert len(found[0]) == len(found[1]) >= 2
        boxes = [np.array([[d.x0_px, d.y0_px, d.x1_px, d.y1_px] for d in f]) for f in found]
        assert (np.diag(iou_matrix(*boxes)) >= 0.95).all()
        assert [d.cls for d in found[0]] == [d.cls for d in found[1]]
        assert np.allclose([d.score for d in found[0]], [d.score for d in found[1]], atol=0.03)


def test_nms_keeps_the_best_of_overlapping_boxes_per_class():
    a = Detection("car", 0.9, 0, 0, 10, 10)
    b = Detection("car", 0.8, 1, 1, 11, 11)
    c = Detection("person", 0.7, 1, 1, 11, 11)
    assert nms([a, b, c]) == [a, c]


def test_missing_yolo_model_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="YOLO model not found"):
        YoloOnnx(tmp_path / "mine.onnx")


def test_packaged_ssd_finds_the_cars_on_the_nextbase_frame():
    image = cv2.imread(str(need_real(NEXTBASE_JPG)))
    cars = [d for d in SsdMobileNet().detect(image) if d.cls == "car"]
    assert cars, "no car found"
    lead = max(cars, key=lambda d: (d.x1_px - d.x0_px) * (d.y1_px - d.y0_px))
    assert 900 < (lead.x0_px + lead.x1_px) / 2 < 1150 and 650 < (lead.y0_px + lead.y1_px) / 2 < 780


class _FixedSize:
    """A stand-in detector that finds a 'stop sign' only when it is >= 40 px tall in its input
    after a resize to 100 px high (as a fixed-input model would)."""

    name = "stub"

    def detect(self, bgr):
        h, w = bgr.shape[:2]
        scale = 100 / h
        ys, xs = np.nonzero(bgr[:, :, 2] > 200)
        if not len(ys) or (ys.max() - ys.min() + 1) * scale < 40:
            return []
        return [Detection("stop sign", 0.9, float(xs.min()), float(ys.min()), float(xs.max() + 1),
                          float(ys.max() + 1))]


def test_upper_tiles_find_what_the_full_frame_pass_misses_in_frame_pixels():
    from drivelake.processors.detectors import UpperTiles

    image = np.zeros((400, 1200, 3), np.uint8)
    image[50:150, 1000:1060, 2] = 255  # 100 px tall: 25 px after the full frame's resize
    assert _FixedSize().detect(image) == []
    [det] = UpperTiles(_FixedSize(), 3).detect(image)  # tiles 240 px tall: 42 px
    assert (det.x0_px, det.y0_px, det.x1_px, det.y1_px) == (1000, 50, 1060, 150)


def test_yolox_grid_output_decodes_to_frame_pixels(tmp_path):
    from drivelake.processors.yolox import YoloxOnnx, anchor_grid

    cells, strides = anchor_grid(64)  # 8x8 + 4x4 + 2x2 rows
    assert len(cells) == 84 and strides[0] == 8 and strides[-1] == 32
    out = np.zeros((1, 84, 85))
    row = 2 * 8 + 3  # stride-8 cell x=3, y=2
    out[0, row, :5] = [0.5, 0.5, np.log(2.0), 0.0, 0.9]  # centre (28, 20), 16 x 8 px
    out[0, row, 5 + 11] = 0.8  # stop sign: 0.72 after objectness
    out[0, 70, :5] = [0, 0, 0, 0, 0.9]
    out[0, 70, 5 + 14] = 0.9  # a bird: not a traffic class
    _constant_model(tmp_path / "yolox.onnx", out)
    [det] = YoloxOnnx(tmp_path / "yolox.onnx").detect(np.zeros((64, 128, 3), np.uint8))
    assert det.cls == "stop sign" and det.score == pytest.approx(0.72)
    # scale 0.5, padded at the top-left: input pixels / 0.5
    assert (det.x0_px, det.y0_px, det.x1_px, det.y1_px) == pytest.approx((40, 32, 72, 48))


def test_a_model_of_another_layout_is_refused_naming_the_file(tmp_path):
    from drivelake.processors.model_cache import ModelError
    from drivelake.processors.yolox import YoloxOnnx

    _constant_model(tmp_path / "v8.onnx", np.zeros((1, 84, 3)))
    with pytest.raises(ModelError, match=r"v8\.onnx: output \[1, 84, 3\] is not the YOLOX layout"):
        YoloxOnnx(tmp_path / "v8.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"not a model")
    with pytest.raises(ModelError, match=r"junk\.onnx: not a usable ONNX model"):
        YoloxOnnx(tmp_path / "junk.onnx")


def test_the_packaged_yolox_is_the_recorded_file_and_the_default():
    from drivelake.processors.model_cache import sha256_of
    from drivelake.processors.objects import Objects, detector_for
    from drivelake.processors.yolox import PACKAGED, PACKAGED_SHA256

    assert sha256_of(PACKAGED) == PACKAGED_SHA256
    assert detector_for(Objects.defaults).name == "yolox-onnx:yolox_nano.onnx+3-upper-tiles"


def test_packaged_yolox_finds_the_cars_on_the_nextbase_frame():
    from drivelake.processors.yolox import YoloxOnnx

    image = cv2.imread(str(need_real(NEXTBASE_JPG)))
    cars = [d for d in YoloxOnnx().detect(image) if d.cls == "car"]
    lead = max(cars, key=lambda d: (d.x1_px - d.x0_px) * (d.y1_px - d.y0_px))
    assert 900 < (lead.x0_px + lead.x1_px) / 2 < 1150 and 650 < (lead.y0_px + lead.y1_px) / 2 < 780


def test_a_box_cut_by_a_tile_edge_is_left_to_the_whole_frame_pass():
    from drivelake.processors.detectors import UpperTiles, tile_detections

    image = np.zeros((400, 1200, 3), np.uint8)
    image[100:300, 1000:1060, 2] = 255  # crosses the tiles' bottom edge at row 240
    assert _FixedSize().detect(image[:240, 700:])  # the tile alone sees its top 140 rows
    assert tile_detections(_FixedSize(), image, 700, 1200, 240) == ([], [])  # cut: dropped
    [whole] = UpperTiles(_FixedSize(), 3).detect(image)  # the whole-frame pass finds it whole
    assert (whole.y0_px, whole.y1_px) == (100, 300)


def test_an_object_across_a_seam_between_tiles_is_stitched_into_one_box():
    """3 tiles over 1200 columns: [0, 444], [378, 822], [756, 1200]. An object over columns
    700-900 is cut in the middle and the right tile (each sees a part touching its cut side)
    and too small for the whole-frame pass; the two halves become one box. Dropping the halves,
    as before, lost it."""
    from drivelake.processors.detectors import UpperTiles, tile_detections

    image = np.zeros((400, 1200, 3), np.uint8)
    image[50:150, 700:900, 2] = 255
    assert _FixedSize().detect(image) == []
    [det] = UpperTiles(_FixedSize(), 3).detect(image)
    assert (det.x0_px, det.y0_px, det.x1_px, det.y1_px) == (700, 50, 900, 150)
    whole, [half] = tile_detections(_FixedSize(), image, 378, 822, 240)
    assert whole == [] and (half.x0_px, half.x1_px) == (700, 822)


def test_a_half_the_whole_frame_pass_saw_whole_is_not_added_again():
    from drivelake.processors.detectors import Detection, stitched

    half = Detection("car", 0.8, 800, 50, 822, 150)
    whole = Detection("car", 0.6, 700, 48, 900, 152)
    assert stitched([half], [whole]) == []
    assert stitched([half], []) == [half]  # a half with no partner and no whole: kept


@pytest.mark.parametrize("fps, overrides, step", [
    (30.0, {}, 3), (15.0, {}, 2), (10.0, {}, 1), (2.0, {}, 1), (60.0, {}, 6), (120.0, {}, 12),
    (15.0, {"every_n_frames": 3}, 3), (30.0, {"rate_hz": 0}, 1)])
def test_objects_look_at_about_10_frames_a_second(fps, overrides, step):
    """Every 3rd frame at 30 fps, every 2nd at 15 (5 passes a second lost oncoming cars), every
    frame of a 2 fps image sequence; `every_n_frames` skips more where set."""
    from drivelake.ingest.profile import CameraSpec
    from drivelake.processors.base import DriveContext
    from drivelake.processors.objects import Objects

    ctx = DriveContext("p", "d", "scene", fps, 320, 180, np.arange(4) / fps, np.zeros(4),
                       np.full(4, 10.0), CameraSpec((320, 180), "scene*"))
    proc = Objects(ctx, overrides)
    assert proc.step_frames == step
    assert [k for k in range(13) if proc.wants_colour(k)] == list(range(0, 13, step))
