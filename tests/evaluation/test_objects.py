"""Signage detection recall on hand-made truth boxes and detections."""

from __future__ import annotations

import pytest

from drivelake.evaluation.objects import iou, object_recall


def _box(frame, cls, x0, y0, x1, y1, drive_id="d"):
    return {"drive_id": drive_id, "frame": frame, "class": cls,
            "x0_px": x0, "y0_px": y0, "x1_px": x1, "y1_px": y1}


def test_iou_of_boxes():
    assert iou((0, 0, 10, 10), (0, 0, 10, 10)) == 1.0
    assert iou((0, 0, 10, 10), (5, 0, 15, 10)) == pytest.approx(50 / 150)
    assert iou((0, 0, 10, 10), (10, 0, 20, 10)) == 0.0


def test_recall_per_class_and_height_on_the_frames_looked_at():
    truth = [
        _box(10, "stop sign", 100, 100, 110, 110),       # 10 px at 540 rows = 20 at 1080: found
        _box(12, "stop sign", 100, 100, 105, 105),       # 5 px -> 10: missed
        _box(13, "stop sign", 100, 100, 150, 150),       # off the every-2nd stride: not counted
        _box(20, "traffic light", 300, 50, 310, 80),     # 30 px -> 60: found only as a light
        _box(22, "traffic light", 300, 50, 310, 80),     # detected elsewhere in the frame: missed
        _box(500, "traffic light", 300, 50, 310, 80),    # outside the windows: not counted
    ]
    detected = [
        _box(10, "stop sign", 101, 101, 111, 111),
        _box(12, "traffic light", 100, 100, 105, 105),   # wrong class
        _box(20, "traffic light", 300, 52, 310, 82),
        _box(22, "traffic light", 600, 50, 610, 80),
    ]
    got = object_recall(truth, detected, {"d": ([(0, 100)], 2)}, {"d": 540})
    assert got["stop sign"]["all"] == {"n_boxes": 2, "recall": 0.5}
    assert got["stop sign"]["20-40"] == {"n_boxes": 1, "recall": 1.0}
    assert got["stop sign"]["0-20"] == {"n_boxes": 1, "recall": 0.0}
    assert got["traffic light"]["all"] == {"n_boxes": 2, "recall": 0.5}
    assert got["traffic light"]["40-80"]["n_boxes"] == 2


def test_a_drive_the_detector_never_ran_on_counts_nothing():
    got = object_recall([_box(10, "stop sign", 0, 0, 50, 50, drive_id="e")], [], {}, {})
    assert got == {}
