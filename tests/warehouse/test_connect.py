"""DuckDB views over the lake, the layered SQL files and the exported catalog."""

import datetime as dt

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from drivelake.warehouse import Lake, connect, export_catalog
from drivelake.warehouse.connect import sql_files

UTC = dt.UTC


def _frames(drive: str, cam: str, ts0: float, n: int, with_dist: bool = True) -> pa.Table:
    cols = {"participant_id": ["P01"] * n, "drive_id": [drive] * n, "camera": [cam] * n,
            "frame": list(range(n)),
            "ts_utc": [dt.datetime.fromtimestamp(ts0 + i / 10, UTC) for i in range(n)]}
    if with_dist:
        cols["dist_m"] = [float(i) for i in range(n)]
    return pa.table(cols)


def test_empty_lake_has_typed_views_for_every_table(tmp_path):
    con = connect(tmp_path)
    assert con.execute("SELECT count(*) FROM frames").fetchone() == (0,)
    types = dict(con.execute("SELECT column_name, column_type FROM (DESCRIBE frames)").fetchall())
    assert types["ts_utc"] == "TIMESTAMP WITH TIME ZONE" and types["frame"] == "BIGINT"
    assert con.execute("SELECT count(*) FROM visit_summary").fetchone() == (0,)


def test_views_read_all_drives_and_prune_by_participant(tmp_path):
    lake = Lake(tmp_path)
    lake.write_drive("frames", _frames("P01_a", "scene", 0, 3), "P01", dt.date(2026, 1, 1), "P01_a")
    frames_b = _frames("P02_b", "scene", 0, 2).set_column(0, "participant_id",
                                                          pa.array(["P02"] * 2))
    lake.write_drive("frames", frames_b, "P02", dt.date(2026, 1, 2), "P02_b")
    con = connect(lake)
    counts = con.execute(
        "SELECT participant_id, count(*) FROM frames GROUP BY 1 ORDER BY 1").fetchall()
    assert counts == [("P01", 3), ("P02", 2)]
    plan = con.execute(
        "EXPLAIN ANALYZE SELECT * FROM frames WHERE participant_id = 'P02'").fetchall()
    assert "Scanning Files: 1/2" in plan[0][1]


def test_column_missing_from_every_file_reads_as_null(tmp_path):
    lake = Lake(tmp_path)
    path = lake.drive_path("frames", "P01", dt.date(2026, 1, 1), "P01_a")
    path.parent.mkdir(parents=True)
    pq.write_table(_frames("P01_a", "scene", 0, 2, with_dist=False), path)  # an older writer
    row = connect(lake).execute("SELECT dist_m, speed_mps FROM frames LIMIT 1").fetchone()
    assert row == (None, None)


def test_sql_files_are_applied_in_name_order():
    names = [n for n, _ in sql_files()]
    assert names == sorted(names) and names[0].startswith("015_")


def test_exported_catalog_opens_in_a_plain_duckdb_client(tmp_path):
    lake = Lake(tmp_path / "lake")
    lake.write_drive("frames", _frames("P01_a", "scene", 0, 4), "P01", dt.date(2026, 1, 1), "P01_a")
    out, _ = export_catalog(lake, tmp_path / "study.duckdb")
    con = duckdb.connect(str(out), read_only=True)
    assert con.execute("SELECT count(*) FROM frames").fetchone() == (4,)
    assert con.execute("SELECT count(*) FROM frame_positions").fetchone() == (4,)
