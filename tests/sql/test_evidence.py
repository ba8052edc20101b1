"""Evidence views (halts, stop-line and turn association, signage) on small hand-built tables."""

from __future__ import annotations

import pyarrow as pa
import pytest

from drivelake.warehouse import Lake, RunLog, connect
from tests.sql.test_visits import DAY, DRIVE, _drive, _marks

KEYS = {"participant_id": "P01", "drive_id": DRIVE}


def _lake(tmp_path, speed=lambda k: 10.0) -> Lake:
    """A 40 s drive north at 10 Hz (dist_m = frame metres), a mark at 150 m, and a drives row."""
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    frames = lake.read("frames").to_pylist()
    for f in frames:
        f["speed_mps"] = speed(f["frame"])
    lake.write_drive("frames", pa.Table.from_pylist(frames), "P01", DAY, DRIVE)
    lake.write_drive("drives", pa.Table.from_pylist([{**KEYS, "drive_date": DAY,
                                                      "scene_width_px": 1920,
                                                      "scene_height_px": 1080}]),
                     "P01", DAY, DRIVE)
    _marks(lake, ("A", 150.05, 0.0))
    return lake


def _at_fps(lake: Lake, fps: float) -> None:
    """The drives row says both cameras ran at `fps` (frame counts then scale by fps / 30)."""
    row = {**lake.read("drives").to_pylist()[0], "scene_fps": fps, "cabin_fps": fps}
    lake.write_drive("drives", pa.Table.from_pylist([row]), "P01", DAY, DRIVE)


def _ran(lake: Lake, *steps: str) -> None:
    log = RunLog(lake)
    for step in steps:
        log.add(step=step, status="ok", participant_id="P01", drive_id=DRIVE)


def _write(lake: Lake, table: str, rows: list[dict]) -> None:
    lake.write_drive(table, pa.Table.from_pylist([{**KEYS, **r} for r in rows]), "P01", DAY, DRIVE)


def test_halts_from_speed_alone_and_with_motion(tmp_path):
    lake = _lake(tmp_path, speed=lambda k: 0.0 if 100 <= k < 130 or 200 <= k < 205 else 5.0)
    rows = connect(lake).execute("SELECT halt_no, start_frame, end_frame FROM halts").fetchall()
    assert rows == [(1, 100, 129)]  # the 0.5 s stand-still is not a halt
    # with motion: M2 says moving on frames 100-114 although the lagging overlay says 0
    _write(lake, "motion", [{"frame": k, "m2_smooth_px": 5.0 if k < 115 or k >= 135 else 0.1}
                            for k in range(401)])
    rows = connect(lake).execute("SELECT start_frame, end_frame FROM halts").fetchall()
    assert rows == [(115, 129)]


@pytest.mark.parametrize("fps, halts", [(30.0, []), (15.0, [(100, 129)])])
def test_m2_is_compared_per_30_fps_frame_interval(tmp_path, fps, halts):
    """M2 is the image's motion between consecutive frames: 1.6 px at 15 fps is the motion of
    0.8 px at 30, under the 1 px limit; at 30 fps it is over it."""
    lake = _lake(tmp_path, speed=lambda k: 0.0 if 100 <= k < 130 else 5.0)
    _at_fps(lake, fps)
    _write(lake, "motion", [{"frame": k, "m2_smooth_px": 1.6 if 100 <= k < 130 else 8.0}
                            for k in range(401)])
    assert connect(lake).execute("SELECT start_frame, end_frame FROM halts").fetchall() == halts


def test_lagging_overlay_speed_is_tolerated_when_m2_says_still(tmp_path):
    lake = _lake(tmp_path, speed=lambda k: 1.5 if 100 <= k < 130 else 8.0)
    _write(lake, "motion", [{"frame": k, "m2_smooth_px": 0.0 if 100 <= k < 130 else 6.0}
                            for k in range(401)])
    halts = connect(lake).execute("SELECT start_frame, end_frame FROM halts").fetchall()
    assert halts == [(100, 129)]


def test_the_stop_line_crossing_nearest_the_approach_is_the_visits(tmp_path):
    lake = _lake(tmp_path)
    _write(lake, "stopline_crossings", [
        {"crossing_no": 1, "crossing_frame": 60, "crossing_dist_m": 60.0},    # in window, 90 m off
        {"crossing_no": 2, "crossing_frame": 140, "crossing_dist_m": 140.0},  # the one
        {"crossing_no": 3, "crossing_frame": 300, "crossing_dist_m": 300.0}])  # outside the window
    rows = connect(lake).execute("SELECT crossing_frame, n_crossings_in_window FROM visit_stopline"
                                 ).fetchall()
    assert rows == [(140, 1)]


def test_a_line_crossed_before_the_closest_approach_beats_a_nearer_one_after_it(tmp_path):
    """The mark is at 150 m: the stop line 12 m before it is the visit's, not the far side's
    crosswalk edge 4 m after it; with only lines after it, the nearest of those."""
    lake = _lake(tmp_path)
    _write(lake, "stopline_crossings", [
        {"crossing_no": 1, "crossing_frame": 138, "crossing_dist_m": 138.0},
        {"crossing_no": 2, "crossing_frame": 154, "crossing_dist_m": 154.0},
        {"crossing_no": 3, "crossing_frame": 170, "crossing_dist_m": 170.0}])
    query = "SELECT crossing_frame, n_crossings_in_window FROM visit_stopline"
    assert connect(lake).execute(query).fetchall() == [(138, 3)]
    lake = _lake(tmp_path / "after")
    _write(lake, "stopline_crossings", [
        {"crossing_no": 1, "crossing_frame": 170, "crossing_dist_m": 170.0},
        {"crossing_no": 2, "crossing_frame": 154, "crossing_dist_m": 154.0}])
    assert connect(lake).execute(query).fetchall() == [(154, 2)]


def test_maneuver_is_the_nearby_turn_else_straight_and_unknown_before_motion_ran(tmp_path):
    lake = _lake(tmp_path)
    con = connect(lake)
    assert con.execute("SELECT maneuver, missing FROM visit_maneuver").fetchall() == \
        [(None, "motion not run")]
    _ran(lake, "motion")
    maneuvers = connect(lake).execute("SELECT maneuver FROM visit_maneuver").fetchall()
    assert maneuvers == [("straight",)]
    _write(lake, "turns", [
        {"turn_no": 1, "direction": "right", "start_frame": 60, "peak_frame": 70, "end_frame": 80},
        {"turn_no": 2, "direction": "left", "start_frame": 140, "peak_frame": 155,
         "end_frame": 170}])
    rows = connect(lake).execute("SELECT maneuver, turn_start_frame, turn_end_frame "
                                 "FROM visit_maneuver").fetchall()
    assert rows == [("left", 140, 170)]


def _detections(cls: str, frames, x0, y0, x1, y1) -> list[dict]:
    return [{"frame": k, "det_no": 0, "class": cls, "score": 0.8, "x0_px": x0, "y0_px": y0,
             "x1_px": x1, "y1_px": y1} for k in frames]


@pytest.mark.parametrize("rows, signage", [
    (_detections("stop sign", range(100, 125), 1500, 400, 1560, 460), "stop_sign"),
    (_detections("stop sign", range(100, 115), 1500, 400, 1560, 460), "none"),  # 15 frames
    (_detections("stop sign", range(100, 125), 300, 400, 360, 460), "none"),  # left half
    (_detections("stop sign", range(100, 125), 1500, 200, 1700, 400), "none"),  # 200 px tall
    (_detections("traffic light", range(100, 130), 900, 100, 930, 170), "traffic_light"),
    (_detections("traffic light", range(100, 130), 100, 100, 130, 170), "none"),  # off-centre
    (_detections("traffic light", range(100, 130), 900, 100, 930, 200), "none"),  # 100 px tall
    (_detections("traffic light", range(100, 140), 900, 100, 930, 170)
     + _detections("stop sign", range(100, 125), 1500, 400, 1560, 460), "traffic_light"),
])
def test_signage_by_the_twenty_frame_rule_with_the_spatial_filters(tmp_path, rows, signage):
    lake = _lake(tmp_path)
    _ran(lake, "objects")
    for n, r in enumerate(rows):
        r["det_no"] = n
    _write(lake, "objects", rows)
    assert connect(lake).execute("SELECT signage FROM visit_signage").fetchall() == [(signage,)]


@pytest.mark.parametrize("fps, signage", [(30.0, "none"), (15.0, "stop_sign")])
def test_the_twenty_frames_are_at_30_fps_so_a_15_fps_drive_needs_ten(tmp_path, fps, signage):
    """12 detections are 0.4 s of a 30 fps drive, under the paper's 20 frames (0.67 s), and
    0.8 s of a 15 fps one, over it."""
    lake = _lake(tmp_path)
    _at_fps(lake, fps)
    _ran(lake, "objects")
    _write(lake, "objects", _detections("stop sign", range(100, 112), 1500, 400, 1560, 460))
    assert connect(lake).execute("SELECT signage FROM visit_signage").fetchall() == [(signage,)]


def test_a_light_that_qualified_counts_on_the_frames_it_is_followed_through(tmp_path):
    """8 frames of a 70 px head (under the 85 px limit), then 20 more as it grows to 100-140 px
    over the car pulling up under it: 28 frames of one light, a signalised junction. The same
    tall boxes with no qualifying frame, or cut off by a gap of 12 frames, do not count."""
    small = _detections("traffic light", range(100, 108), 900, 100, 930, 170)
    tall = [dict(r, y1_px=200.0 + 2 * k) for k, r in enumerate(
        _detections("traffic light", range(108, 128), 900, 100, 930, 200))]
    after_gap = [dict(r, frame=r["frame"] + 12) for r in tall]
    query = "SELECT signage, traffic_light_frames FROM visit_signage"
    for name, rows, expected in (("followed", small + tall, [("traffic_light", 28)]),
                                 ("tall only", tall, [("none", 0)]),
                                 ("after a gap", small + after_gap, [("none", 8)])):
        lake = _lake(tmp_path / name.replace(" ", "_"))
        _ran(lake, "objects")
        _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(rows)])
        assert connect(lake).execute(query).fetchall() == expected, name


@pytest.mark.parametrize("processor, track_no, signage", [
    ("objects:13", 4, "traffic_light"),
    ("objects:13", None, "none"),  # boxes the tracker did not follow: a facade's windows
    ("objects:12", None, "traffic_light"),  # before lights were tracked: the paper's rule
])
def test_a_light_box_counts_only_on_a_signal_track(tmp_path, processor, track_no, signage):
    lake = _lake(tmp_path)
    _ran(lake, "objects")
    _write(lake, "objects", [dict(r, processor=processor, track_no=track_no) for r in
                             _detections("traffic light", range(100, 130), 900, 100, 930, 170)])
    assert connect(lake).execute("SELECT signage FROM visit_signage").fetchall() == [(signage,)]


def test_signage_is_unknown_with_a_reason_before_objects_ran(tmp_path):
    lake = _lake(tmp_path)
    assert connect(lake).execute("SELECT signage, missing FROM visit_signage").fetchall() == \
        [(None, "objects not run")]


def test_a_run_of_another_participants_drive_with_the_same_id_does_not_count(tmp_path):
    lake = _lake(tmp_path)
    log = RunLog(lake)
    for step in ("objects", "motion"):
        log.add(step=step, status="ok", participant_id="P02", drive_id=DRIVE)
    con = connect(lake)
    assert con.execute("SELECT missing FROM visit_signage").fetchall() == [("objects not run",)]
    assert con.execute("SELECT missing FROM visit_maneuver").fetchall() == [("motion not run",)]


def test_stop_sign_leaves_the_view_after_its_last_detection(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects")
    _write(lake, "objects", _detections("stop sign", range(100, 125), 1500, 400, 1560, 460))
    row = connect(lake).execute("SELECT stop_sign_first_frame, stop_sign_out_of_view_frame "
                                "FROM visit_signage").fetchone()
    assert row == (100, 125)



def test_a_detector_run_on_every_other_frame_counts_each_detection_twice(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects")
    rows = [dict(r, every_n_frames=2) for r in
            _detections("stop sign", range(100, 126, 2), 1500, 400, 1560, 460)]  # 13 frames
    _write(lake, "objects", rows)
    got = connect(lake).execute("""SELECT signage, stop_sign_frames, stop_sign_out_of_view_frame
                                   FROM visit_signage""").fetchone()
    assert got == ("stop_sign", 26, 126)


def test_traffic_density_is_a_one_second_average_with_side_on_boxes_as_cross_traffic(tmp_path):
    lake = _lake(tmp_path)  # 10 Hz: a 1 s window is the frame and 5 either side
    _ran(lake, "objects")
    rows = [{"frame": k, "det_no": 0, "class": "car", "score": 0.9, "x0_px": 100, "y0_px": 100,
             "x1_px": 140, "y1_px": 140} for k in range(100, 110)]  # head-on
    rows += [{"frame": 105, "det_no": 1, "class": "truck", "score": 0.9, "x0_px": 500,
              "y0_px": 100, "x1_px": 700, "y1_px": 160}]  # side-on: cross traffic
    rows += [{"frame": 105, "det_no": 2, "class": "person", "score": 0.9, "x0_px": 0,
              "y0_px": 0, "x1_px": 10, "y1_px": 30}]  # not a vehicle
    _write(lake, "objects", rows)
    got = {r[0]: r[1:] for r in connect(lake).execute(
        "SELECT frame, n_vehicles, n_cross, vehicles_avg, cross_traffic_avg FROM traffic_density"
    ).fetchall()}
    assert got[105][:2] == (2, 1)
    assert got[104][:2] == (1, 0)
    # frame 105 averages frames 100..110: ten cars and the truck over 11 frames
    assert got[105][2] == pytest.approx(11 / 11) and got[105][3] == pytest.approx(1 / 11)
    assert got[112][2] == pytest.approx(3 / 11)  # cars on 107..109 of frames 107..117
    assert got[90][2] == 0.0


def test_a_stop_sign_is_followed_past_the_height_limit_to_where_it_leaves_the_view(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects")
    rows = _detections("stop sign", range(100, 125), 1500, 400, 1560, 460)  # 60 px: qualifies
    rows += _detections("stop sign", range(125, 141), 1600, 300, 1800, 500)  # 200 px: too tall
    rows += _detections("stop sign", [175], 1600, 300, 1800, 500)  # after a 34-frame gap: not it
    rows += _detections("stop sign", range(125, 141), 100, 300, 300, 500)  # left half: ignored
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(rows)])
    con = connect(lake)
    assert con.execute("SELECT signage, stop_sign_frames, stop_sign_out_of_view_frame "
                       "FROM visit_signage").fetchone() == ("stop_sign", 25, 141)
    assert con.execute("SELECT qualified_last_frame, tracked_last_frame FROM int_stop_sign_track"
                       ).fetchone() == (124, 140)


@pytest.mark.parametrize("rows, reach_m, signage", [
    # a signal head seen only 20-40 m past the closest approach is the road beyond's (after a
    # turn, the next junction's): it does not make this junction signalised
    (_detections("traffic light", range(170, 191), 900, 100, 930, 170), 40, "traffic_light"),
    # a back-to-back neighbour's sign, 50-80 m past
    (_detections("stop sign", range(200, 230), 1500, 400, 1560, 460), 90, "stop_sign"),
])
def test_signs_and_lights_seen_past_the_junction_do_not_count(tmp_path, rows, reach_m, signage):
    """... unless signage_after_m is set to reach that far."""
    lake = _lake(tmp_path)  # the mark at 150 m; frames are metres
    _ran(lake, "objects")
    _write(lake, "objects", rows)
    assert connect(lake).execute("SELECT signage FROM visit_signage").fetchone() == ("none",)
    path = tmp_path / "region.toml"
    path.write_text(f"signage_after_m = {reach_m}\n")
    assert connect(lake, params=path).execute("SELECT signage FROM visit_signage"
                                              ).fetchone() == (signage,)
