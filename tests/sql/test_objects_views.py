"""Tracked road users and lamp states per visit (int_visit_tracks, int_visit_entry_objects) on
small hand-built tables: a 40 s drive at 10 Hz past one mark (tests.sql.test_evidence)."""

from __future__ import annotations

import pyarrow as pa

from drivelake.warehouse import connect
from tests.sql.test_bounds import LINE
from tests.sql.test_evidence import DAY, DRIVE, KEYS, _detections, _lake, _ran, _write


def _track(no, kind, first, last, first_side, last_side, side="ahead"):
    return {"track_no": no, "kind": kind, "class": "car" if kind == "vehicle" else "person",
            "first_frame": first, "last_frame": last, "n_detections": last - first + 1,
            "max_height_px": 40.0, "side": side, "first_side": first_side,
            "last_side": last_side}


TRACKS = [_track(0, "vehicle", 60, 90, "left", "right"),  # crossed the path
          _track(1, "vehicle", 100, 120, "right", "right", "right"),  # parked on the right
          _track(2, "person", 100, 120, "ahead", "ahead")]


def _lake_with(tmp_path, tracks=TRACKS, steps=("objects", "motion"), yaw_dps=0.0, **extra):
    speed = extra.pop("speed", lambda k: 10.0)
    lake = _lake(tmp_path, speed=speed)
    lake.write_drive("drives", pa.Table.from_pylist([{
        **KEYS, "drive_date": DAY, "scene_width_px": 1920, "scene_height_px": 1080,
        "scene_fps": 10.0}]), "P01", DAY, DRIVE)
    _ran(lake, *steps)
    if "objects" in steps and tracks:
        _write(lake, "object_tracks", list(tracks))
        if rows := extra.pop("objects", None):
            _write(lake, "objects", [dict(r, det_no=0) for r in rows])
    if "motion" in steps:
        _write(lake, "motion", [{"frame": k, "m2_smooth_px": 5.0 if speed(k) else 0.1,
                                 "yaw_rate_dps": yaw_dps} for k in range(401)])
    for table, rows in extra.items():
        _write(lake, table, rows)
    return lake


def _visit_tracks(lake):
    return connect(lake).execute("SELECT unique_vehicles, crossing_vehicles FROM visit_summary"
                                 ).fetchone()


def test_unique_and_crossing_vehicles_per_visit(tmp_path):
    assert _visit_tracks(_lake_with(tmp_path)) == (2, 1)


def test_a_sweep_across_the_view_while_the_ego_turns_is_no_crossing(tmp_path):
    assert _visit_tracks(_lake_with(tmp_path, yaw_dps=30.0)) == (2, 0)  # 90 deg over 3 s


def test_crossings_are_not_measured_without_motion_and_nothing_without_objects(tmp_path):
    assert _visit_tracks(_lake_with(tmp_path / "a", steps=("objects",))) == (2, None)
    lake = _lake_with(tmp_path / "b", steps=("motion",))
    con = connect(lake)
    assert con.execute("SELECT unique_vehicles, crossing_vehicles, objects_missing "
                       "FROM visit_summary").fetchone() == (None, None, "objects not run")
    assert con.execute("SELECT DISTINCT unique_vehicles FROM traffic_density").fetchall() in (
        [], [(None,)])


def test_no_tracks_is_measured_and_none(tmp_path):
    assert _visit_tracks(_lake_with(tmp_path, tracks=[])) == (0, 0)


def test_the_light_at_the_approach_a_halt_at_red_and_people_at_entry(tmp_path):
    lights = [dict(d, light_state="red" if d["frame"] <= 120 else "green")
              for d in _detections("traffic light", range(100, 130), 900, 100, 930, 170)]
    person = _track(2, "person", 135, 145, "ahead", "ahead")
    lake = _lake_with(tmp_path, tracks=[TRACKS[0], person], objects=lights,
                      speed=lambda k: 0.0 if 106 <= k <= 119 else 8.0,
                      stopline_crossings=LINE)
    _ran(lake, "stoplines")
    row = connect(lake).execute("SELECT entry_frame, light_at_approach, halted_at_red, "
                                "pedestrians_at_entry FROM visit_summary").fetchone()
    assert row == (140, "red", True, 1)  # 11 red readings and 9 green in the 3 s before entry


def test_green_all_the_way_is_no_halt_at_red(tmp_path):
    lights = [dict(d, light_state="green")
              for d in _detections("traffic light", range(100, 130), 900, 100, 930, 170)]
    lake = _lake_with(tmp_path, tracks=[], objects=lights, stopline_crossings=LINE)
    _ran(lake, "stoplines")
    row = connect(lake).execute("SELECT light_at_approach, halted_at_red, pedestrians_at_entry "
                                "FROM visit_summary").fetchone()
    assert row == ("green", False, 0)
