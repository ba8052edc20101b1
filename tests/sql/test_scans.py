"""Head scans, visit scans by zone, and the marts, on small hand-built tables."""

from __future__ import annotations

import datetime as dt

import pyarrow as pa
import pytest

from drivelake.warehouse import Lake, connect
from tests.sql.test_bounds import STOP_SIGN
from tests.sql.test_evidence import KEYS, _at_fps, _lake, _ran, _write
from tests.sql.test_visits import DAY, DRIVE, T0


def _cabin(lake: Lake, yaw_by_frame: dict[int, float | None], n: int = 401,
           rowless: frozenset[int] = frozenset()) -> None:
    """Cabin frames on the same 10 Hz clock as the scene, and head pose rows (none for the
    frames in `rowless`; a None yaw is a row without an angle)."""
    scene = lake.read("frames").to_pylist()
    cabin = [{**KEYS, "camera": "cabin", "frame": k, "ts_utc": T0 + dt.timedelta(seconds=k / 10)}
             for k in range(n)]
    lake.write_drive("frames", pa.Table.from_pylist(scene + cabin), "P01", DAY, DRIVE)
    _write(lake, "headpose", [{"frame": k, "yaw_deg": yaw_by_frame.get(k, 0.0)} for k in range(n)
                              if k not in rowless])


def _yaw(*spans: tuple[int, list[float]]) -> dict[int, float]:
    out = {}
    for start, values in spans:
        out.update({start + i: v for i, v in enumerate(values)})
    return out


def test_scans_need_five_frames_past_threshold_and_compound_scans_keep_their_peak(tmp_path):
    lake = _lake(tmp_path)
    _cabin(lake, _yaw((10, [30.0] * 8),  # a left scan
                      (30, [25, 40, 30, 45, 25, 22]),  # compound: one scan, peak 45
                      (50, [-35.0] * 3),  # too short
                      (60, [-35, -50, -35, -30, -25])))  # a right scan
    rows = connect(lake).execute("""SELECT scan_id, direction, start_frame, peak_frame, end_frame,
                                           peak_yaw_deg FROM head_scans""").fetchall()
    assert rows == [(1, "left", 10, 10, 17, 30.0), (2, "left", 30, 33, 35, 45.0),
                    (3, "right", 60, 61, 64, -50.0)]


def test_a_return_inside_the_threshold_ends_a_scan_only_if_it_lasts_as_a_scan_must(tmp_path):
    """Fewer than scan_min_return_frames (5 at 30 fps) measured back inside +-20 deg between two
    stretches on one side do not end the scan; five do, as does crossing to the other side;
    frames without a pose in the return do not count toward it. 0 gives the paper's rule."""
    lake = _lake(tmp_path)
    _cabin(lake, _yaw((10, [40, 50, 55, 10, 5, 12, 52, 45, 30]),  # 3 inside: one scan
                      (40, [-40, -41, -42, -43, -44, 0, 0, 0, 0, 0, -45, -46, -47, -48, -49]),
                      (70, [40, 41, 42, 43, 44, 0, 0, -45, -46, -47, -48, -49]),  # across
                      (100, [40, 45, 50, 5, None, None, None, 48, 42, 30])))  # 1 measured inside
    rows = connect(lake).execute("""SELECT direction, start_frame, peak_frame, end_frame,
                                           peak_yaw_deg FROM head_scans ORDER BY scan_id""")
    assert rows.fetchall() == [("left", 10, 12, 18, 55.0), ("right", 40, 44, 44, -44.0),
                               ("right", 50, 54, 54, -49.0), ("left", 70, 74, 74, 44.0),
                               ("right", 77, 81, 81, -49.0), ("left", 100, 102, 109, 50.0)]
    paper = tmp_path / "paper.toml"
    paper.write_text("scan_min_return_frames = 0\n")
    n = connect(lake, params=paper).execute("SELECT count(*) FROM head_scans").fetchone()[0]
    assert n == 4  # the first and the last fall apart into parts of 3 frames: too short


@pytest.mark.parametrize("fps, n_scans", [(30.0, 0), (15.0, 1)])
def test_the_five_scan_frames_are_at_30_fps(tmp_path, fps, n_scans):
    """Three frames past the threshold are 0.1 s at 30 fps (under the paper's 5 frames) and
    0.2 s at 15 fps (over the same 0.17 s)."""
    lake = _lake(tmp_path)
    _at_fps(lake, fps)
    _cabin(lake, _yaw((10, [35.0] * 3)))
    assert connect(lake).execute("SELECT count(*) FROM head_scans").fetchone() == (n_scans,)


def test_a_scan_runs_on_across_frames_without_a_pose_and_is_flagged(tmp_path):
    lake = _lake(tmp_path)
    _cabin(lake, _yaw((10, [30, 50, 80, None, None, 70, 40, 25]),  # lost at the peak: one scan
                      (40, [-30, -40, -45, -40, -30])),  # fully measured
           rowless=frozenset({90, 91}))  # no rows at all, among frames looking ahead
    rows = connect(lake).execute("""SELECT direction, start_frame, end_frame, peak_yaw_deg,
                                           n_frames, unmeasured_frames, peak_unmeasured
                                    FROM head_scans ORDER BY scan_id""").fetchall()
    assert rows == [("left", 10, 17, 80.0, 6, 2, True), ("right", 40, 44, -45.0, 5, 0, False)]


def test_visit_scans_by_zone_and_the_visit_summary(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "headpose")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(STOP_SIGN)])  # entry 125
    _cabin(lake, _yaw((108, [30, 40, 60, 40, 30]),  # peak 110: approach zone and near entry
                      (138, [-30, -45, -70, -45, -30]),  # peak 140: inside and near entry
                      (300, [50] * 6)))  # far from the intersection
    con = connect(lake)
    zones = con.execute("""SELECT scan_id, in_approach, in_bounds, near_entry FROM visit_scans
                           ORDER BY scan_id""").fetchall()
    assert zones == [(1, True, False, True), (2, False, True, True)]
    row = con.execute("""SELECT signage, maneuver, entry_frame, exit_frame, scans_approach,
                                scans_inside, scans_near_entry, max_yaw_inside_deg,
                                round(dist_inside_m, 1), reason
                         FROM visit_summary""").fetchone()
    assert row == ("stop_sign", "straight", 125, 155, 1, 1, 2, 70.0, 30.0, None)
    month = con.execute("SELECT participant_id, month, visits, visits_with_bounds "
                        "FROM participant_month").fetchall()
    assert month == [("P01", "2026-05", 1, 1)]


def test_summary_keeps_flagged_visits_with_their_reason(tmp_path):
    lake = _lake(tmp_path)
    row = connect(lake).execute("SELECT visit_id IS NOT NULL, entry_frame, reason "
                                "FROM visit_summary").fetchone()
    assert row == (True, None, "objects not run")


def test_scan_counts_are_null_where_the_head_pose_was_not_measured_and_zero_where_none(tmp_path):
    from drivelake.warehouse import RunLog

    def summary(lake):
        return connect(lake).execute("SELECT entry_frame, scans_approach, scans_inside, "
                                     "scans_missing FROM visit_summary").fetchone()

    lake = _lake(tmp_path / "a")
    _ran(lake, "objects", "motion")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(STOP_SIGN)])
    assert summary(lake) == (125, None, None, "headpose not run")
    RunLog(lake).add(step="headpose", status="no_input", participant_id="P01", drive_id=DRIVE,
                     message="no cabin video")
    assert summary(lake) == (125, None, None, "headpose: no cabin video")
    RunLog(lake).add(step="headpose", status="failed", participant_id="P01", drive_id=DRIVE)
    assert summary(lake) == (125, None, None, "headpose failed")
    _ran(lake, "headpose")
    _cabin(lake, {})  # measured: the driver looked ahead throughout
    assert summary(lake) == (125, 0, 0, None)


def test_a_visit_without_bounds_has_no_zones_to_count_scans_in(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines", "headpose")  # measured: no sign, no turn
    _cabin(lake, _yaw((108, [30, 40, 60, 40, 30])))
    row = connect(lake).execute("SELECT entry_frame, scans_approach, scans_inside, scans_missing, "
                                "reason FROM visit_summary").fetchone()
    assert row == (None, None, None, "no bounds", "none_straight")
