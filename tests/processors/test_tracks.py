"""Tracking detections across frames: synthetic road users with known identities."""

from __future__ import annotations

import numpy as np

from drivelake.processors.tracks import iou_matrix, side_of, track, track_rows

W = 960


def _det(frame, cls, x0, y0, w, h, score=0.8):
    return {"frame": frame, "class": cls, "score": score, "x0_px": float(x0),
            "y0_px": float(y0), "x1_px": float(x0 + w), "y1_px": float(y0 + h)}


def _scene(gaps=(), weak=(), frames=60):
    """A car crossing left to right at 12 px/frame, a parked car on the right growing as the
    ego nears it, and a pedestrian standing ahead; `gaps` frames lose every detection, and in
    `weak` frames the crossing car scores 0.3."""
    rows = []
    for f in range(frames):
        if f in gaps:
            continue
        rows.append(_det(f, "car", 100 + 12 * f, 300, 80, 50, 0.3 if f in weak else 0.8))
        rows.append(_det(f, "truck" if f % 7 == 0 else "car", 700 + 2 * f, 320 - f, 40 + f,
                         30 + f // 2))
        rows.append(_det(f, "person", 470, 280, 20, 50, 0.6))
    return rows


def test_iou_matrix():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10]], float)
    b = np.array([[5, 0, 15, 10]], float)
    assert np.allclose(iou_matrix(a, b), np.full((2, 1), 50 / 150))


def test_each_road_user_is_one_track_with_its_class_and_sides():
    rows = _scene()
    tracks, track_of = track_rows(rows, fps=30.0, width_px=W)
    assert len(tracks) == 3 and len(track_of) == len(rows)
    by_group = {(t["kind"], t["side"]): t for t in tracks}
    crossing = by_group[("vehicle", "ahead")]
    assert (crossing["first_side"], crossing["last_side"]) == ("left", "right")
    parked = by_group[("vehicle", "right")]
    assert parked["class"] == "car" and parked["n_detections"] == 60  # a truck label now and then
    assert by_group[("person", "ahead")]["first_frame"] == 0


def test_a_gap_of_lost_frames_is_bridged_by_the_motion():
    rows = _scene(gaps=set(range(20, 26)))  # a wiper hides everything for 6 frames
    assert len(track(rows, fps=30.0)) == 3


def test_weak_detections_keep_a_track_but_do_not_start_one():
    rows = _scene(weak=set(range(10, 40)))
    assert len(track(rows, fps=30.0)) == 3
    lone = [_det(f, "car", 500, 100, 30, 20, 0.3) for f in range(10)]
    assert track(lone, fps=30.0) == []


def test_a_track_unseen_for_a_second_is_closed_and_a_new_one_opens():
    rows = [_det(f, "car", 400, 300, 60, 40) for f in [*range(10), *range(50, 60)]]
    assert [len(t) for t in track(rows, fps=30.0)] == [10, 10]


def test_two_detections_are_noise_not_a_track():
    assert track([_det(f, "car", 400, 300, 60, 40) for f in range(2)], fps=30.0) == []


def test_stop_signs_are_not_tracked():
    assert track([_det(f, "stop sign", 400, 300, 60, 60) for f in range(10)], fps=30.0) == []


def test_a_signal_head_seen_pass_after_pass_is_one_signal_track():
    """A head 12 x 30 px growing and drifting up and out as the ego nears it, every 3rd frame."""
    rows = [_det(f, "traffic light", 600 + f / 3, 120 - f / 6, 12 + f / 30, 30 + f / 12, 0.6)
            for f in range(0, 60, 3)]
    tracks, _ = track_rows(rows, fps=30.0, width_px=W, step_frames=3)
    assert [(t["kind"], t["n_detections"]) for t in tracks] == [("signal", 20)]


# light boxes YOLOX-Nano put on the window grid of a near building front at an uncontrolled
# junction (simulator, `hard` seed 10707, 960 x 540, every 3rd frame): frame, score, box
FACADE_LIGHTS = [
    (960, .68, 172, 134, 200, 188), (963, .45, 121, 112, 158, 178), (966, .75, 52, 84, 102, 161),
    (969, .30, 0, 62, 25, 139), (975, .31, 241, 111, 256, 137), (978, .39, 214, 96, 235, 117),
    (978, .28, 81, 95, 126, 165), (981, .33, 181, 73, 207, 101), (984, .66, 50, 82, 100, 160),
    (999, .65, 63, 0, 85, 45), (1116, .27, 39, 1, 76, 72), (1146, .64, 188, 143, 214, 192),
    (1170, .51, 297, 145, 308, 170), (1173, .61, 286, 138, 297, 163),
    (1173, .48, 224, 101, 244, 132), (1173, .34, 103, 28, 142, 78), (1176, .78, 48, 0, 98, 54),
    (1176, .43, 46, 81, 91, 155), (1179, .29, 230, 102, 243, 130), (1185, .30, 304, 149, 314, 164),
    (1185, .25, 168, 69, 192, 105), (1185, .25, 217, 96, 236, 128), (1188, .54, 186, 75, 212, 114),
    (1188, .31, 292, 140, 301, 155), (1188, .30, 268, 135, 281, 153), (1191, .73, 67, 3, 116, 62),
    (1191, .28, 162, 80, 179, 98), (1194, .43, 226, 179, 238, 197), (1197, .56, 40, 0, 91, 48),
    (1200, .36, 166, 150, 183, 184)]


def test_light_boxes_jumping_between_the_windows_of_a_facade_hold_no_track():
    rows = [_det(f, "traffic light", x0, y0, x1 - x0, y1 - y0, score)
            for f, score, x0, y0, x1, y1 in FACADE_LIGHTS]
    assert track(rows, fps=30.0, step_frames=3) == []


def test_sides_of_the_frame():
    assert [side_of(x) for x in (0.1, 0.45, 0.55, 0.61)] == ["left", "ahead", "ahead", "right"]


def _passed_parked_car(score=0.8):
    """A parked car passed at the kerb, detected 5 times a second (every 3rd frame at 15 fps):
    its box grows faster than its velocity foresees (IoU 0.16 from the first pass to the
    second), the second holding the first (containment 0.75)."""
    boxes = [(500, 220, 40, 30), (510, 215, 90, 60), (530, 205, 190, 115)]
    return [_det(3 * k, "car", x, y, w, h, score) for k, (x, y, w, h) in enumerate(boxes)]


def test_a_near_car_growing_faster_than_its_box_predicts_stays_one_track():
    rows = _passed_parked_car()
    first, second = (np.array([[r["x0_px"], r["y0_px"], r["x1_px"], r["y1_px"]]]) for r in rows[:2])
    assert iou_matrix(first, second)[0, 0] < 0.2
    assert track(rows, fps=15.0, step_frames=3) == [[0, 1, 2]]


def test_a_track_needs_about_0_3_s_of_detection_passes():
    """At 5 passes a second two detections make a track; at 10 a second two are noise."""
    two = _passed_parked_car()[:2]
    assert track(two, fps=15.0, step_frames=3) == [[0, 1]]
    assert track(two, fps=30.0, step_frames=3) == []
    assert track([*two, _det(6, "car", 512, 214, 100, 66)], fps=30.0, step_frames=3) == [[0, 1, 2]]


def test_a_weak_detection_of_the_grown_car_extends_its_track_but_never_opens_one():
    """Weak detections join a track, after its confident one or just before it, but alone
    they are never one."""
    first, second, third = _passed_parked_car()
    assert track([first, {**second, "score": 0.3}], fps=15.0, step_frames=3) == [[0, 1]]
    assert track([{**first, "score": 0.3}, second], fps=15.0, step_frames=3) == [[0, 1]]
    weak = [{**r, "score": 0.3} for r in (first, second, third)]
    assert track(weak, fps=15.0, step_frames=3) == []


def test_an_oncoming_car_seen_weakly_before_it_is_seen_surely_is_one_track():
    """A `hard` 1080p dusk drive, 10 passes a second: an oncoming car scores 0.26-0.32 on three
    passes as it nears and 0.83 and 0.82 on the two as it passes. Two confident detections are
    noise at this rate; with the weak ones before them, reached back along its path, it is one
    track of five from its first sight. With the third pass lost, the chain reaches over the gap
    (the second box is half inside the fourth), and a weak box elsewhere is not taken."""
    passes = [(699, 0.28, (830, 489, 893, 533)), (702, 0.32, (808, 487, 880, 541)),
              (705, 0.26, (713, 483, 871, 556)), (708, 0.83, (608, 483, 846, 585)),
              (711, 0.82, (328, 478, 639, 603))]
    rows = [_det(f, "car", x0, y0, x1 - x0, y1 - y0, score)
            for f, score, (x0, y0, x1, y1) in passes]
    assert track(rows, fps=30.0, step_frames=3) == [[0, 1, 2, 3, 4]]
    elsewhere = _det(705, "car", 100, 480, 60, 40, 0.3)
    assert track([*rows[:2], elsewhere, *rows[3:]], fps=30.0, step_frames=3) == [[0, 1, 3, 4]]


def test_a_car_crossing_a_width_per_pass_stays_one_track():
    """A crossing car (60 x 25 px) detected every 3rd frame at 15 fps moves 55 px between
    passes: its boxes never overlap, so only the sideways stage for tracks seen once joins
    them. Seen from the stage's limits: a box twice as tall, or in other rows, or 2 widths
    away is another road user."""
    crossing = [_det(3 * k, "car", 480 - 55 * k, 228, 60, 25) for k in range(4)]
    assert track(crossing, fps=15.0, step_frames=3) == [[0, 1, 2, 3]]
    first = crossing[0]
    for other in (_det(3, "car", 425, 215, 60, 50),   # twice as tall
                  _det(3, "car", 425, 260, 60, 25),   # other rows
                  _det(3, "car", 360, 228, 60, 25)):  # 2 widths away
        assert track([first, other], fps=15.0, step_frames=3) == []


def test_an_oncoming_car_sweeping_past_stays_one_track():
    """An oncoming car passed at night on a `hard` drive (960x540, 10 passes a second): its box
    grows and sweeps left ~100 px, then ~200 px a pass. The second box holds half the first
    (containment); the third overlaps only where the first change, taken whole, foresees it
    (IoU 0.26 against 0.0 with the last box and 0.10 with a 0.4 share of the change)."""
    boxes = [(321, 248, 407, 290), (221, 239, 367, 315), (2, 247, 221, 334)]
    rows = [_det(162 + 3 * k, "car", x0, y0, x1 - x0, y1 - y0, 0.85)
            for k, (x0, y0, x1, y1) in enumerate(boxes)]
    assert track(rows, fps=30.0, step_frames=3) == [[0, 1, 2]]
