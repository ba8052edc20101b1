"""Scan metrics per visit and zone, and the cohort marts, on small hand-built tables.

The drive of tests.sql.test_evidence: 10 Hz, 1 m per frame, a stop sign with entry at frame
125 (12.5 s, 125 m) and exit at 155. Zones: approach frames 105-125 (20 m), inside 125-155,
near entry 75-175 (+-5 s).
"""

from __future__ import annotations

import pyarrow as pa
import pytest

from drivelake.warehouse import Lake, connect
from tests.sql.test_bounds import STOP_SIGN
from tests.sql.test_evidence import KEYS, _lake, _ran, _write
from tests.sql.test_scans import _cabin, _yaw
from tests.sql.test_visits import DAY, DRIVE

COLUMNS = ("zone, cabin_frames, round(pose_coverage, 3), scans, scans_left, scans_right, "
           "max_left_deg, max_right_deg, round(first_scan_s, 2), round(beyond_threshold_s, 2), "
           "metrics_missing")


def _stop_sign_visit(tmp_path, yaw: dict[int, float], steps=("objects", "motion",
                                                                     "headpose")) -> Lake:
    lake = _lake(tmp_path)
    lake.write_drive("drives", pa.Table.from_pylist([{**KEYS, "drive_date": DAY,
                                                      "scene_width_px": 1920,
                                                      "scene_height_px": 1080,
                                                      "cabin_fps": 10.0}]), "P01", DAY, DRIVE)
    _ran(lake, *steps)
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(STOP_SIGN)])
    if "headpose" in steps:
        _cabin(lake, yaw)
    return lake


def _metrics(lake: Lake) -> list[tuple]:
    return connect(lake).execute(f"SELECT {COLUMNS} FROM visit_scan_metrics "
                                 "ORDER BY zone").fetchall()


SCANS = _yaw((108, [30, 40, 60, 40, 30]),  # left, peak 60 at frame 110: approach, near entry
             (138, [-30, -45, -70, -45, -30]),  # right, peak 70 at 140: inside, near entry
             (300, [50] * 6))  # far from the intersection


def test_each_zone_counts_its_scans_by_side_with_time_beyond_threshold_and_coverage(tmp_path):
    lake = _stop_sign_visit(tmp_path, SCANS)
    assert _metrics(lake) == [
        ("approach", 21, 1.0, 1, 1, 0, 60.0, None, -1.7, 0.5, None),
        ("inside", 31, 1.0, 1, 0, 1, None, 70.0, 1.3, 0.5, None),
        ("near_entry", 101, 1.0, 2, 1, 1, 60.0, 70.0, -1.7, 1.0, None),
    ]


def test_a_zone_mostly_without_head_pose_is_not_measured_and_says_so(tmp_path):
    lake = _stop_sign_visit(tmp_path, SCANS)
    pose = lake.read("headpose").to_pylist()
    for row in pose:  # no face found on frames 130-160
        if 130 <= row["frame"] <= 160:
            row["yaw_deg"] = None
    lake.write_drive("headpose", pa.Table.from_pylist(pose), "P01", DAY, DRIVE)
    rows = {r[0]: r for r in _metrics(lake)}
    assert rows["inside"] == ("inside", 31, pytest.approx(5 / 31, abs=1e-3), None, None, None,
                              None, None, None, None,
                              "pose coverage below scan_min_pose_coverage")
    assert rows["near_entry"][2] == pytest.approx(70 / 101, abs=1e-3)
    assert rows["near_entry"][3:6] == (1, 1, 0)  # the right scan lost its frames: not counted
    assert rows["approach"][3] == 1


def test_metrics_are_null_without_head_pose_and_zero_where_the_driver_looked_ahead(tmp_path):
    lake = _stop_sign_visit(tmp_path / "none", {}, steps=("objects", "motion"))
    assert {r[1:] for r in _metrics(lake)} == {
        (0, None, None, None, None, None, None, None, None, "headpose not run")}
    from drivelake.warehouse import RunLog

    RunLog(lake).add(step="headpose", status="no_input", participant_id="P01", drive_id=DRIVE,
                     message="no cabin video")
    assert {r[1:] for r in _metrics(lake)} == {
        (0, None, None, None, None, None, None, None, None, "headpose: no cabin video")}
    summary = connect(lake).execute("SELECT visits, visits_measured, scans_per_visit "
                                    "FROM participant_scan_summary WHERE signage = 'all' "
                                    "AND maneuver = 'all'").fetchall()
    assert summary == [(1, 0, None)] * 3  # a rate over no measured visit is NULL, not 0
    lake = _stop_sign_visit(tmp_path / "ahead", {})
    assert _metrics(lake) == [(zone, n, 1.0, 0, 0, 0, None, None, None, 0.0, None)
                              for zone, n in (("approach", 21), ("inside", 31),
                                              ("near_entry", 101))]


def test_a_visit_without_bounds_keeps_three_rows_with_the_reason(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines", "headpose")  # measured: no sign, no turn
    _cabin(lake, SCANS)
    rows = connect(lake).execute("SELECT zone, scans, pose_coverage, metrics_missing "
                                 "FROM visit_scan_metrics ORDER BY zone").fetchall()
    assert rows == [(z, None, None, "none_straight") for z in ("approach", "inside",
                                                                "near_entry")]


def test_participant_marts_carry_the_group_and_the_visits_behind_each_rate(tmp_path):
    lake = _stop_sign_visit(tmp_path, SCANS)
    lake.write_batch("participants", pa.Table.from_pylist(
        [{"participant_id": "P01", "group_label": "vfl", "field_loss_side": "left"}]),
        "participants")
    con = connect(lake)
    summary = con.execute("""SELECT group_label, field_loss_side, signage, maneuver, visits,
                                    visits_measured, scans_per_visit, left_scans_per_visit,
                                    mean_max_deg, share_with_scan
                             FROM participant_scan_summary WHERE zone = 'near_entry'
                             ORDER BY signage, maneuver""").fetchall()
    assert summary == [("vfl", "left", "all", "all", 1, 1, 2.0, 1.0, 70.0, 1.0),
                       ("vfl", "left", "all", "straight", 1, 1, 2.0, 1.0, 70.0, 1.0),
                       ("vfl", "left", "stop_sign", "all", 1, 1, 2.0, 1.0, 70.0, 1.0),
                       ("vfl", "left", "stop_sign", "straight", 1, 1, 2.0, 1.0, 70.0, 1.0)]
    month = con.execute("""SELECT month, signage, maneuver, scans_per_visit
                           FROM participant_month_scans WHERE zone = 'approach'
                           ORDER BY signage, maneuver""").fetchall()
    assert month == [("2026-05", "all", "all", 1.0), ("2026-05", "all", "straight", 1.0),
                     ("2026-05", "stop_sign", "all", 1.0)]
    assert con.execute("SELECT group_label FROM participant_month").fetchone() == ("vfl",)


def test_polars_frames_equal_the_duckdb_rows_of_every_mart(tmp_path):
    from drivelake.cohort import frame

    lake = _stop_sign_visit(tmp_path, SCANS)
    lake.write_batch("participants", pa.Table.from_pylist(
        [{"participant_id": "P01", "group_label": "control"}]), "participants")
    con = connect(lake)
    for view in ("visit_summary", "visit_scan_metrics", "participant_month",
                 "participant_scan_summary", "participant_month_scans", "visit_scans"):
        result = con.execute(f"SELECT * FROM {view}")
        columns = [d[0] for d in result.description]
        expected = result.fetchall()
        data = frame(view, con=con)
        assert data.height == len(expected) > 0, view
        assert sorted(data.select(columns).rows(), key=repr) == sorted(expected, key=repr), view
        assert ("group_label" in data.columns) == ("participant_id" in columns), view
    assert con.sql("SELECT * FROM participant_scan_summary").pl().height > 0  # .pl() works
    with pytest.raises(KeyError, match="no view or table 'visit_sumary'"):
        frame("visit_sumary", con=con)
