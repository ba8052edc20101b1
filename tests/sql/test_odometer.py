"""The odometer lookups of sql/015_odometer.sql, on one hand-built drive with exact answers.

Drive P01/D1 (10 Hz): 1 m per frame up to frame 99, stopped at 100 m on frames 100-149 (across
the block border at frame 128), then 1 m per frame again up to frame 199. Frames 60-70 have no
odometer. P02/D1 has the same drive id and frame numbers at 2 m per frame, so any lookup that
mixed the two drives up would give a wrong frame.
"""

from __future__ import annotations

import datetime as dt

import pyarrow as pa
import pytest

from drivelake.warehouse import Lake, connect

T0 = dt.datetime(2026, 5, 4, 12, 0, tzinfo=dt.UTC)
DAY = dt.date(2026, 5, 4)


def _p01_dist_m(frame: int) -> float | None:
    if 60 <= frame <= 70:
        return None
    return float(min(frame, 100) + max(0, frame - 149))


@pytest.fixture(scope="module")
def con(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("odometer"))
    for pid, dist in (("P01", _p01_dist_m), ("P02", lambda f: 2.0 * f)):
        lake.write_drive("frames", pa.Table.from_pylist([
            {"participant_id": pid, "drive_id": "D1", "camera": "scene", "frame": f,
             "ts_utc": T0 + dt.timedelta(seconds=f / 10), "dist_m": dist(f)}
            for f in range(200)]), pid, DAY, "D1")
    return connect(lake)


def _lookup(con, call: str, column: str, targets: list, pid: str = "P01") -> list:
    """at_frame of each target, in the order given; `call` names the probes `probes`."""
    rows = con.execute(
        f"WITH probes AS (SELECT ? AS participant_id, 'D1' AS drive_id, t.i, t.v AS {column} "
        f"FROM (SELECT unnest(range(len(?))) AS i, unnest(?) AS v) t) "
        f"SELECT i, at_frame FROM {call} ORDER BY i", [pid, targets, targets]).fetchall()
    return [frame for _, frame in rows]


def test_first_frame_at_or_past_a_distance(con):
    targets = [50.0, 50.5, 65.0, 100.0, 100.5, -5.0, 1e6, None]
    assert _lookup(con, "odometer_at_or_past('probes')", "target_m", targets) == [
        50, 51, 71, 100, 150, 0, None, None]


def test_last_frame_at_or_before_a_distance(con):
    targets = [100.0, 99.5, 65.0, -1.0, 1e6, 127.0]
    assert _lookup(con, "odometer_at_or_before('probes', false)", "target", targets) == [
        149, 99, 59, None, 199, 176]


def test_last_frame_at_or_before_a_time(con):
    targets = [(T0 + dt.timedelta(seconds=s)).timestamp() for s in (10.05, 6.5, 12.8, -1.0, 100.0)]
    assert _lookup(con, "odometer_at_or_before('probes', true)", "target", targets) == [
        100, 59, 128, None, 199]


def test_frame_by_number_carries_time_and_distance(con):
    rows = con.execute(
        "WITH probes AS (SELECT 'P01' AS participant_id, 'D1' AS drive_id, unnest([120, 65, 500]) "
        "AS target_frame) SELECT target_frame, at_frame, at_dist_m, at_ts_utc "
        "FROM odometer_at_frame('probes') ORDER BY target_frame").fetchall()
    assert rows == [(65, None, None, None), (120, 120, 100.0, T0 + dt.timedelta(seconds=12)),
                    (500, None, None, None)]


def test_drives_sharing_an_id_stay_apart(con):
    found = _lookup(con, "odometer_at_or_past('probes')", "target_m", [50.0, 51.0], pid="P02")
    assert found == [25, 26]
    assert _lookup(con, "odometer_at_or_past('probes')", "target_m", [50.0], pid="P03") == [None]


def test_probe_rows_come_back_whole_and_once(con):
    rows = con.execute(
        "WITH probes AS (SELECT * FROM (VALUES ('P01', 'D1', 'a', 10.0), ('P01', 'D1', 'a', 10.0),"
        " ('P02', 'D1', 'b', 10.0)) t(participant_id, drive_id, tag, target_m)) "
        "SELECT participant_id, tag, target_m, at_frame, at_dist_m "
        "FROM odometer_at_or_past('probes') ORDER BY participant_id").fetchall()
    assert rows == [("P01", "a", 10.0, 10, 10.0), ("P01", "a", 10.0, 10, 10.0),
                    ("P02", "b", 10.0, 5, 10.0)]
