"""Per-drive derived tables: written once, read by `connect`, rewritten only where an input
changed, and equal to the views computed live."""

from __future__ import annotations

import json
from pathlib import Path

from drivelake.warehouse import Lake, connect, connection_mode
from drivelake.warehouse.derive import (
    DERIVED_VIEWS,
    closure,
    derived_dir,
    manifest_current,
    refresh,
    stale_drives,
)
from drivelake.warehouse.params import load_params
from tests.sql.test_bounds import LINE, STOP_SIGN
from tests.sql.test_evidence import DRIVE, _lake, _ran, _write
from tests.sql.test_scans import _cabin, _yaw

SUMMARY = "SELECT * FROM visit_summary ORDER BY visit_id"


def _study(tmp_path: Path) -> Lake:
    """One drive past a stop sign with a stop line, a turn-free pass and two glances."""
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines", "headpose")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(STOP_SIGN)])
    _write(lake, "stopline_crossings", LINE)
    _cabin(lake, _yaw((108, [30, 40, 60, 40, 30]), (138, [-30, -45, -70, -45, -30])))
    return lake


def _refresh(lake: Lake) -> dict[str, list[str]]:
    with lake.writer():
        return refresh(lake, echo=lambda _l: None)


def _files(lake: Lake) -> dict[str, int]:
    """Each derived file with its modification time (ns)."""
    return {str(p.relative_to(derived_dir(lake))): p.stat().st_mtime_ns
            for p in derived_dir(lake).glob("*/*/*/*.parquet")}


def _rewritten(before: dict[str, int], after: dict[str, int]) -> set[str]:
    return {name.split("/")[0] for name, mtime in after.items() if before.get(name) != mtime}


def test_derived_tables_equal_the_live_views_and_connect_reads_them(tmp_path):
    lake = _study(tmp_path)
    live = connect(lake).execute(SUMMARY).fetchall()
    assert connection_mode(connect(lake))[0] == "live"  # nothing derived yet
    assert set(_refresh(lake)) == {DRIVE}
    assert _rewritten({}, _files(lake)) == set(DERIVED_VIEWS)
    con = connect(lake)
    assert connection_mode(con) == ("derived", None)
    assert con.execute(SUMMARY).fetchall() == live
    assert live[0][6:8] == ("stop_sign", "straight")  # the fixture is not empty
    live_con = connect(lake, live=True)  # binding every view live takes DuckDB ~1-2 min
    for view in ("visits", "bounds", "head_scans", "visit_scans", "traffic_density"):
        query = f"SELECT * FROM {view} ORDER BY ALL"
        assert con.execute(query).fetchall() == live_con.execute(query).fetchall()


def test_a_parameter_change_rewrites_only_the_views_that_read_it(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    before = _files(lake)
    (lake.root / "params.toml").write_text("scan_yaw_threshold_deg = 35\n")
    assert connection_mode(connect(lake))[0] == "live"  # stale until refreshed
    _refresh(lake)
    assert _rewritten(before, _files(lake)) == {"head_scans", "visit_scans", "int_zone_pose",
                                                "visit_scan_metrics", "visit_summary"}
    assert connection_mode(connect(lake))[0] == "derived"
    assert stale_drives(lake, load_params(lake.root / "params.toml")) == []


def test_a_new_processor_file_rewrites_its_dependants_only(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    before = _files(lake)
    _write(lake, "stopline_crossings", [dict(LINE[0], crossing_frame=141, crossing_dist_m=141.0)])
    _refresh(lake)
    expected = {v for v in DERIVED_VIEWS if "stopline_crossings" in closure(v)}
    assert _rewritten(before, _files(lake)) == expected
    assert "visits" not in expected and "head_scans" not in expected and "bounds" in expected
    assert _refresh(lake) == {}  # current: nothing rewritten


def _view_sql(con, view: str) -> str:
    return con.execute("SELECT sql FROM duckdb_views() WHERE view_name = ?", [view]).fetchone()[0]


def test_connect_reads_the_compacted_files_until_a_table_is_written(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    assert lake.manifest_path().exists()
    con = connect(lake)
    assert "/_compact/" in _view_sql(con, "visit_summary")
    compacted = {v: con.execute(f"SELECT * FROM {v} ORDER BY ALL").fetchall()
                 for v in DERIVED_VIEWS}
    lake.manifest_path().unlink()  # each drive's files, which equal the live views (above)
    per_drive = connect(lake)
    assert connection_mode(per_drive) == ("derived", None)
    assert "/_compact/" not in _view_sql(per_drive, "visit_summary")
    for view, rows in compacted.items():
        assert rows == per_drive.execute(f"SELECT * FROM {view} ORDER BY ALL").fetchall(), view
    _refresh(lake)  # nothing to recompute: the manifest is back
    assert lake.manifest_path().exists()
    _write(lake, "stopline_crossings", [dict(LINE[0], crossing_frame=141, crossing_dist_m=141.0)])
    assert not lake.manifest_path().exists()  # the write took the manifest away
    assert connection_mode(connect(lake))[0] == "live"  # the stamps say stale
    _refresh(lake)
    con = connect(lake)
    assert "/_compact/" in _view_sql(con, "visit_stopline")
    assert con.execute("SELECT crossing_frame FROM visit_stopline").fetchall() == [(141,)]


def test_a_manifest_written_by_other_sql_is_not_trusted(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    manifest = json.loads(lake.manifest_path().read_text())
    lake.manifest_path().write_text(json.dumps({**manifest, "sql": "an older release"}))
    assert not manifest_current(lake, load_params(None))
    con = connect(lake)  # falls back to each drive's stamps, which are current
    assert connection_mode(con) == ("derived", None)
    assert "/_compact/" not in _view_sql(con, "visit_summary")


def test_other_parameters_at_query_time_are_computed_live_and_say_so(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    other = tmp_path / "other.toml"
    other.write_text("scan_yaw_threshold_deg = 65\nscan_min_frames = 1\n")
    con = connect(lake, params=other)
    mode, reason = connection_mode(con)
    assert mode == "live" and "parameters differ" in reason
    query = "SELECT scans_approach, scans_inside FROM visit_summary"
    assert con.execute(query).fetchone() == (0, 1)  # the -70 deg glance alone
    assert connect(lake).execute(query).fetchone() == (1, 1)  # the lake's derived tables


def test_a_drive_removed_from_the_lake_loses_its_derived_files(tmp_path):
    lake = _study(tmp_path)
    _refresh(lake)
    for path in lake.root.glob("*/participant_id=P01/*/*.parquet"):
        path.unlink()
    _refresh(lake)
    assert _files(lake) == {}
