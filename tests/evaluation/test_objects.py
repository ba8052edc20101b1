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


def test_light_state_agreement_counts_detected_heads_of_20_px_and_more():
    from drivelake.evaluation.objects import light_state_agreement

    def head(frame, state, y1=80):
        return {**_box(frame, "traffic light", 300, 50, 310, y1), "light_state": state}

    truth = [head(1, "red"), head(2, "red"), head(3, "green"), head(4, "green", y1=55),
             _box(5, "stop sign", 100, 100, 110, 110) | {"light_state": None}]
    detected = [head(1, "red"), head(2, "unknown"), head(3, "green"),
                head(4, "red", y1=55),  # 5 px -> 10 at 1080 rows: too small to count
                {**_box(3, "traffic light", 0, 0, 5, 5), "light_state": "red"}]  # no truth head
    report = light_state_agreement(truth, detected, {"d": 540})
    assert report["n_boxes"] == 3 and report["agreement"] == pytest.approx(2 / 3)
    assert report["unknown"] == pytest.approx(1 / 3)
    assert report["confusion"] == {"red": {"red": 1, "unknown": 1}, "green": {"green": 1}}
    # in the video's own pixels a 15 px head is under 20 px, a 30 px one over
    truth += [head(6, "red", y1=65)]
    detected += [head(6, "green", y1=65)]
    assert light_state_agreement(truth, detected, {"d": 540})["n_boxes"] == 4
    native = light_state_agreement(truth, detected, {"d": 540}, at_rows=None)
    assert native["n_boxes"] == 3 and native["agreement"] == pytest.approx(2 / 3)


def test_unique_vehicle_counts_per_visit_window():
    """A truth car counts where it shows (half its box or more, 20 px at 1080 rows) for a third
    of a second inside the window: 10 frames at 30 fps, 5 at 15."""
    from drivelake.evaluation.objects import unique_vehicle_counts

    def user(frame, uid, h=30, kind="car", share=1.0):
        return {"drive_id": "d", "frame": frame, "user_id": uid, "kind": kind,
                "x0_px": 0, "y0_px": 0, "x1_px": 40, "y1_px": h, "visible_share": share}

    truth = ([user(f, "a") for f in range(0, 40)] + [user(f, "b") for f in range(30, 37)]
             + [user(f, "c", h=5) for f in range(0, 40)]  # too small at 540 rows (10 at 1080)
             + [user(f, "hidden", share=0.4) for f in range(0, 40)]  # behind a nearer car
             + [user(f, "p", kind="pedestrian") for f in range(0, 40)])
    tracks = [{"drive_id": "d", "kind": "vehicle", "first_frame": 2, "last_frame": 38,
               "max_height_px": 30.0},
              {"drive_id": "d", "kind": "vehicle", "first_frame": 500, "last_frame": 600,
               "max_height_px": 30.0}]
    windows = [{"drive_id": "d", "visit_id": "v1", "start_frame": 0, "end_frame": 100},
               {"drive_id": "d", "visit_id": "v2", "start_frame": 400, "end_frame": 700}]
    report = unique_vehicle_counts(truth, tracks, windows, {"d": 540}, {"d": 30.0})
    assert report["visits"] == [{"visit_id": "v1", "drive_id": "d", "truth": 1, "tracked": 1},
                                {"visit_id": "v2", "drive_id": "d", "truth": 0, "tracked": 1}]
    at_15_fps = unique_vehicle_counts(truth, tracks, windows, {"d": 540}, {"d": 15.0})
    assert at_15_fps["visits"][0] == {"visit_id": "v1", "drive_id": "d", "truth": 2,
                                      "tracked": 1}  # b: 7 >= 5
    assert report["within_one"] == 1.0 and report["mean_abs_diff"] == 0.5


def test_vehicle_counts_by_the_drives_light():
    from drivelake.evaluation.objects import counts_by_light, light_of_drives

    light_of = light_of_drives([{"drive_id": "a", "lighting": "dusk", "glare": 0.6},
                                {"drive_id": "b", "lighting": "dusk", "glare": 0.0},
                                {"drive_id": "c", "lighting": "night", "glare": None},
                                {"drive_id": "e", "lighting": None, "glare": 0.0}])
    assert light_of == {"a": "dusk + glare", "b": "dusk", "c": "night"}
    visits = [{"drive_id": "a", "truth": 3, "tracked": 0}, {"drive_id": "a", "truth": 3,
                                                             "tracked": 2},
              {"drive_id": "b", "truth": 2, "tracked": 2}, {"drive_id": "x", "truth": 1,
                                                             "tracked": 9}]
    assert counts_by_light(visits, light_of) == {
        "dusk": {"n_visits": 1, "within_one": 1.0},
        "dusk + glare": {"n_visits": 2, "within_one": 0.5}}


def test_the_drives_light_is_read_where_the_truth_drives_table_gives_it(tmp_path):
    from drivelake.evaluation.truth import load_drive_light

    (tmp_path / "visits.csv").write_text("drive_id,mark_id,signage,maneuver,entry_frame,"
                                         "exit_frame\n")
    assert load_drive_light(tmp_path) is None  # no drives table
    (tmp_path / "drives.csv").write_text("drive_id,camera\nd1,garmin\n")
    assert load_drive_light(tmp_path) is None  # it does not say the light
    (tmp_path / "drives.csv").write_text("name,lighting\nd1,night\n")
    assert load_drive_light(tmp_path) is None  # nor which drive
    (tmp_path / "drives.csv").write_text("drive_id,lighting\nd1,night\n")
    assert load_drive_light(tmp_path) == [{"drive_id": "d1", "lighting": "night", "glare": 0.0}]
