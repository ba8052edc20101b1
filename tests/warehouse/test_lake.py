"""Lake layout, atomic replacement, schema conformance and the writer lock."""

import datetime as dt
import os

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from drivelake.warehouse import Lake, LakeLocked, RunLog
from drivelake.warehouse.lake import write_parquet_atomic

DAY = dt.date(2026, 5, 4)


def _frames(n: int, drive: str = "P01_20260504T113000") -> pa.Table:
    return pa.table({"participant_id": ["P01"] * n, "drive_id": [drive] * n,
                     "camera": ["scene"] * n, "frame": list(range(n))[::-1]})


def test_drive_file_lives_in_its_hive_partition_sorted_by_key(tmp_path):
    lake = Lake(tmp_path)
    path = lake.write_drive("frames", _frames(5), "P01", DAY, "P01_20260504T113000")
    assert path == (tmp_path / "frames/participant_id=P01/drive_date=2026-05-04"
                    / "P01_20260504T113000.parquet")
    table = pq.read_table(path, partitioning=None)
    assert table.column_names[:4] == ["participant_id", "drive_id", "camera", "frame"]
    assert table["frame"].to_pylist() == [0, 1, 2, 3, 4]
    assert pq.ParquetFile(path).metadata.row_group(0).column(3).statistics.has_min_max


def test_rewriting_a_drive_replaces_it_and_leaves_no_temp_files(tmp_path):
    lake = Lake(tmp_path)
    lake.write_drive("frames", _frames(5), "P01", DAY, "P01_20260504T113000")
    lake.write_drive("frames", _frames(3), "P01", DAY, "P01_20260504T113000")
    assert lake.read("frames").num_rows == 3
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_drive_that_moves_partition_leaves_no_stale_copy(tmp_path):
    lake = Lake(tmp_path)
    lake.write_drive("frames", _frames(2), "P01", DAY, "P01_20260504T113000")
    lake.write_drive("frames", _frames(2), "P01", DAY + dt.timedelta(days=1), "P01_20260504T113000")
    assert len(lake.files("frames")) == 1 and "2026-05-05" in str(lake.files("frames")[0])


def test_a_failed_write_keeps_the_previous_file(tmp_path, monkeypatch):
    lake = Lake(tmp_path)
    path = lake.write_drive("frames", _frames(4), "P01", DAY, "P01_20260504T113000")
    before = path.read_bytes()

    def crash(*_a, **_k):
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        lake.write_drive("frames", _frames(9), "P01", DAY, "P01_20260504T113000")
    assert path.read_bytes() == before
    assert not list(tmp_path.rglob("*.tmp"))


def test_undeclared_columns_and_missing_keys_are_refused(tmp_path):
    lake = Lake(tmp_path)
    with pytest.raises(ValueError, match="undeclared"):
        lake.write_drive("frames", _frames(1).append_column("junk", pa.array([1])), "P01", DAY, "x")
    with pytest.raises(ValueError, match="required column 'frame'"):
        lake.write_drive("frames", _frames(1).drop_columns(["frame"]), "P01", DAY, "x")


def test_files_carry_table_name_and_schema_version(tmp_path):
    path = Lake(tmp_path).write_drive("frames", _frames(1), "P01", DAY, "d")
    meta = pq.read_schema(path).metadata
    assert meta[b"drivelake.table"] == b"frames" and meta[b"drivelake.schema_version"] == b"2"


def test_second_writer_is_refused_while_the_first_holds_the_lock(tmp_path):
    lake = Lake(tmp_path)
    with lake.writer(), pytest.raises(LakeLocked, match="being written by pid"):
        with Lake(tmp_path).writer(wait_s=0.3):
            pass
    with Lake(tmp_path).writer(wait_s=0.3):  # released afterwards
        pass


def test_writer_lock_sweeps_temp_files_of_a_killed_writer(tmp_path):
    leftover = tmp_path / "frames" / ".x.parquet.123.tmp"
    leftover.parent.mkdir(parents=True)
    leftover.write_bytes(b"partial")
    with Lake(tmp_path).writer():
        pass
    assert not leftover.exists()


def test_runs_record_ok_and_failed_steps(tmp_path):
    lake = Lake(tmp_path)
    log = RunLog(lake)
    with log.timed(step="ingest", code_version="t1") as outcome:
        outcome["drive_id"] = "P01_x"
    with pytest.raises(RuntimeError), log.timed(step="ingest", code_version="t1"):
        raise RuntimeError("bad video")
    rows = lake.read("runs").to_pylist()
    assert [(r["status"], r["drive_id"]) for r in rows] == [("ok", "P01_x"), ("failed", None)]
    assert "bad video" in rows[1]["message"] and rows[0]["duration_s"] >= 0


def test_atomic_write_creates_missing_folders(tmp_path):
    target = tmp_path / "a" / "b" / "t.parquet"
    write_parquet_atomic(pa.table({"x": [1]}), target)
    assert pq.read_table(target)["x"].to_pylist() == [1]
