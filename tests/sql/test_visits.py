"""The `visits` view and the parameter mechanism, on small hand-built tables."""

from __future__ import annotations

import datetime as dt
import math

import pyarrow as pa
import pytest

from drivelake.warehouse import Lake, connect
from drivelake.warehouse.params import ParamsError

T0 = dt.datetime(2026, 5, 4, 12, 0, tzinfo=dt.UTC)
LAT0, LON0 = 42.0, -71.0
M_PER_DEG = 6371008.8 * math.pi / 180
DAY = dt.date(2026, 5, 4)
DRIVE = "P01_20260504T120000"


def _north(lat_m: float, east_m: float = 0.0) -> tuple[float, float]:
    return (LAT0 + lat_m / M_PER_DEG, LON0 + east_m / (M_PER_DEG * math.cos(math.radians(LAT0))))


def _drive(lake: Lake, odometer, fixes_every_s: float = 2.0, skip=(), duration_s: float = 40.0,
           frames: bool = True, video_s: tuple[float, float] | None = None) -> None:
    """A drive at 10 Hz frames whose position along a north-south road is odometer(t); the
    camera records `video_s` (from, to) of the log's time, all of it by default."""
    keys = {"participant_id": "P01", "drive_id": DRIVE}
    fix_times = [t for t in [i * fixes_every_s for i in range(int(duration_s / fixes_every_s) + 1)]
                 if not any(a <= t <= b for a, b in skip)]
    rows = []
    for seq, t in enumerate(fix_times):
        lat, lon = _north(odometer(t))
        rows.append({**keys, "seq": seq, "ts_utc": T0 + dt.timedelta(seconds=t), "lat_deg": lat,
                     "lon_deg": lon, "flag": "ok", "usable": True})
    lake.write_drive("waypoints", pa.Table.from_pylist(rows), "P01", DAY, DRIVE)
    if frames:
        v0, v1 = video_s or (0.0, duration_s)
        n = int(round((v1 - v0) * 10)) + 1
        odo0 = abs_travel(odometer, v0)
        lake.write_drive("frames", pa.Table.from_pylist([
            {**keys, "camera": "scene", "frame": k,
             "ts_utc": T0 + dt.timedelta(seconds=v0 + k / 10),
             "dist_m": round(abs_travel(odometer, v0 + k / 10) - odo0, 6)} for k in range(n)]),
            "P01", DAY, DRIVE)


def abs_travel(odometer, t: float, step: float = 0.01) -> float:
    """Distance travelled (not position) up to t."""
    n = int(round(t / step))
    return round(sum(abs(odometer((i + 1) * step) - odometer(i * step)) for i in range(n)), 6)


def _marks(lake: Lake, *marks: tuple[str, float, float]) -> None:
    rows = [{"mark_id": m, "lat_deg": _north(n, e)[0], "lon_deg": _north(n, e)[1],
             "source_file": "t.csv"} for m, n, e in marks]
    lake.write_batch("marks", pa.Table.from_pylist(rows), "t")


def _visits(lake: Lake, params=None):
    return connect(lake, params=params).execute(
        "SELECT mark_id, pass_no, closest_frame, start_frame, end_frame, reason FROM visits "
        "ORDER BY mark_id, pass_no").fetchall()


def test_straight_pass_gives_a_window_of_100_m_either_side(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("A", 150.05, 0.0))  # off the 1 m frame grid, so no ties
    assert _visits(lake) == [("A", 1, 151, 51, 250, None)]


def test_mark_beside_the_road_is_found_on_the_segment_not_the_nearest_fix(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t, fixes_every_s=4.0)  # fixes every 40 m
    _marks(lake, ("A", 171.05, 6.0))  # between fixes at 160 and 200, 6 m off the road
    [(mark, _, closest, *_rest)] = _visits(lake)
    assert mark == "A" and closest == 172


def test_out_and_back_gives_two_visits(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t if t <= 50 else 1000.0 - 10.0 * t, duration_s=100.0)
    _marks(lake, ("A", 100.05, 0.0))  # the turn-around at 500 m is outside the search radius
    rows = _visits(lake)
    assert [(r[1], r[2]) for r in rows] == [(1, 101), (2, 900)]  # 899.95 m travelled on return


def test_back_to_back_marks_give_overlapping_visits(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("A", 150.05, 0.0), ("B", 210.05, 0.0))
    assert _visits(lake) == [("A", 1, 151, 51, 250, None), ("B", 1, 211, 111, 310, None)]


def test_implausible_passes_are_kept_with_a_reason(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t, skip=[(13.0, 27.0)])  # no fix from 14 s to 26 s
    _marks(lake, ("far", 100.0, 80.0), ("gap", 200.0, 0.0))
    rows = {r[0]: r for r in _visits(lake)}
    assert rows["far"][5] == "too_far" and rows["far"][3] is None
    assert rows["gap"][5] == "gps_gap"


def test_a_log_longer_than_the_video_gives_visits_only_where_the_video_runs(tmp_path):
    """The phantom-visit case: the logger ran 5 min, the camera 10 s in the middle of it."""
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t, duration_s=300.0, video_s=(150.0, 160.0))
    _marks(lake, ("before", 500.05, 0.0), ("during", 1550.05, 0.0), ("after", 1660.05, 0.0))
    rows = {r[0]: r for r in connect(lake).execute(
        "SELECT mark_id, closest_frame, start_frame, end_frame, clipped_start, clipped_end, "
        "reason FROM visits").fetchall()}
    assert rows["during"] == ("during", 51, 0, 100, True, True, None)
    assert rows["before"] == ("before", None, None, None, None, None, "outside_video")
    assert rows["after"][1:4] == (None, None, None) and rows["after"][6] == "outside_video"


def test_drive_without_frames_gives_a_reason_not_an_error(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t, frames=False)
    _marks(lake, ("A", 150.0, 0.0))
    assert _visits(lake) == [("A", 1, None, None, None, "no_odometer")]


def test_window_clipped_by_the_start_of_the_drive_is_flagged(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("A", 60.0, 0.0))
    row = connect(lake).execute(
        "SELECT start_frame, clipped_start, clipped_end FROM visits").fetchone()
    assert row == (0, True, False)


def test_marks_with_no_pass_give_no_rows(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("elsewhere", 5000.0, 0.0))
    assert _visits(lake) == []


def test_a_parameter_file_changes_the_window_without_sql_edits(tmp_path):
    lake = Lake(tmp_path / "lake")
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("A", 150.05, 0.0))
    region = tmp_path / "vermont.toml"
    region.write_text("[params]\nvisit_half_window_m = 50\n")
    assert _visits(lake, params=region) == [("A", 1, 151, 101, 200, None)]
    shown = connect(lake, params=region).execute(
        "SELECT value, source FROM params WHERE name = 'visit_half_window_m'").fetchone()
    assert shown == (50.0, str(region))
    (lake.root / "params.toml").write_text("visit_half_window_m = 30\n")  # the lake's own file
    assert _visits(lake)[0][3:5] == (121, 180)


@pytest.mark.parametrize("body, message", [
    ("[params]\nvisit_half_windw_m = 50\n", "[visit_half_windw_m] unknown parameter"),
    ("visit_half_window_m = 'far'\n", "[visit_half_window_m] must be a number"),
    ("visit_half_window_m = \n", "not valid TOML"),
    ("reference_fps = 0\n", "[reference_fps] must be above 0"),
])
def test_broken_parameter_files_name_the_key(tmp_path, body, message):
    path = tmp_path / "p.toml"
    path.write_text(body)
    with pytest.raises(ParamsError, match=message.replace("[", r"\[").replace("]", r"\]")):
        connect(tmp_path / "lake", params=path)


def test_params_view_lists_paper_defaults():
    con = connect("/nonexistent-lake-for-params")
    rows = dict(con.execute("SELECT name, value FROM params").fetchall())
    assert rows["visit_half_window_m"] == 100 and rows["signage_min_frames"] == 20
    assert rows["traffic_light_max_height_px"] == 85 and rows["scan_yaw_threshold_deg"] == 20


def test_a_gps_outlier_near_the_mark_does_not_move_the_visit(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    path = lake.files("waypoints")[0]
    import pyarrow.parquet as pq

    rows = pq.read_table(path, partitioning=None).to_pylist()
    spike = next(r for r in rows if r["seq"] == 8)  # the fix at 160 m, thrown 20 m east
    spike["lon_deg"] += 20.0 / (M_PER_DEG * math.cos(math.radians(LAT0)))
    lake.write_drive("waypoints", pa.Table.from_pylist(rows), "P01", DAY, DRIVE)
    _marks(lake, ("A", 150.05, 0.0))
    assert _visits(lake) == [("A", 1, 151, 51, 250, None)]
    off = connect(lake).execute("SELECT round(off_track_m) FROM stg_fixes WHERE seq = 8").fetchone()
    assert off == (20.0,)


def _thrown_east(lake: Lake, seqs: dict[int, float]) -> None:
    """The drive's fixes numbered in `seqs` moved that many metres east (GPS outliers)."""
    import pyarrow.parquet as pq

    path = lake.files("waypoints")[0]
    rows = pq.read_table(path, partitioning=None).to_pylist()
    for row in rows:
        row["lon_deg"] += seqs.get(row["seq"], 0.0) / (M_PER_DEG * math.cos(math.radians(LAT0)))
    lake.write_drive("waypoints", pa.Table.from_pylist(rows), "P01", DAY, DRIVE)


def _outliers(lake: Lake) -> list[int]:
    return [seq for (seq,) in connect(lake).execute(
        "SELECT seq FROM stg_fixes WHERE off_track_m > param('visit_outlier_m') ORDER BY seq"
    ).fetchall()]


def test_two_outliers_in_a_row_do_not_take_the_good_fixes_beside_them(tmp_path):
    """Fixes 8 and 9 thrown 30 m east: each is off every line through the fixes around it, but
    the good fixes 7 and 10 lie on the lines that skip the two (by the neighbours alone they
    were 15 m off and went too, leaving a gap of 10 s)."""
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _thrown_east(lake, {8: 30.0, 9: 30.0})
    _marks(lake, ("A", 170.05, 0.0))
    assert _outliers(lake) == [8, 9]
    assert _visits(lake) == [("A", 1, 171, 71, 270, None)]


def test_a_fix_braking_to_a_halt_is_on_the_line_by_the_odometer(tmp_path):
    """20 m/s, braking at 5 m/s2 from 10 s to a halt at 14 s, fixes every 4 s: the fix at 12 s
    lies 30 m further on than the middle of its neighbours in time, exactly where the odometer
    puts it between them."""
    def odometer(t: float) -> float:
        braking = min(max(t - 10.0, 0.0), 4.0)
        return 20.0 * min(t, 10.0) + 20.0 * braking - 2.5 * braking ** 2

    lake = Lake(tmp_path)
    _drive(lake, odometer, fixes_every_s=4.0)
    off = dict(connect(lake).execute("SELECT seq, off_track_m FROM stg_fixes").fetchall())
    assert off[3] == pytest.approx(0.0, abs=0.5)
    assert _outliers(lake) == []


def test_frame_positions_interpolate_the_track_between_fixes(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t, fixes_every_s=2.0, duration_s=10.0)
    rows = dict((f, (lat, lon)) for f, lat, lon in connect(lake).execute(
        "SELECT frame, lat_deg, lon_deg FROM frame_positions").fetchall())
    for frame in (0, 20, 25, 33, 100):  # on fixes, between them, at the last one
        lat, lon = _north(frame * 1.0)
        assert rows[frame] == (pytest.approx(lat, abs=1e-9), pytest.approx(lon, abs=1e-9))


def test_a_mark_no_drive_came_near_is_listed_with_a_reason(tmp_path):
    lake = Lake(tmp_path)
    _drive(lake, lambda t: 10.0 * t)
    _marks(lake, ("on_road", 150.0, 0.0), ("elsewhere", 50_000.0, 50_000.0))
    rows = {r[0]: r[1:] for r in connect(lake).execute(
        "SELECT mark_id, n_visits, n_usable_visits, reason FROM mark_passes").fetchall()}
    assert rows == {"on_road": (1, 1, None), "elsewhere": (0, 0, "no_passes")}
    assert connect(lake).execute("SELECT count(*) FROM visit_summary").fetchone() == (1,)
