"""The exported catalog: DuckDB 1.x clients open it, and views over empty tables find the
files that arrive after the export."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import duckdb
import pytest

from drivelake.warehouse import export_catalog
from tests.sql.test_evidence import _write
from tests.warehouse.test_derive import _refresh, _study

OLD_DUCKDB = "1.1.3"  # the oldest 1.x storage a v1.0.0 file must serve; 1.5.x reads it too


@pytest.fixture(scope="session")
def old_duckdb(tmp_path_factory) -> Path:
    """A throw-away venv with a DuckDB 1.x client from the registry."""
    venv = tmp_path_factory.mktemp("duckdb1") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                           f"duckdb=={OLD_DUCKDB}"], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"duckdb=={OLD_DUCKDB} not installable here: {done.stderr.strip()[-200:]}")
    return python


def test_a_duckdb_1x_client_reads_visit_summary_from_the_catalog(tmp_path, old_duckdb):
    lake = _study(tmp_path / "lake")
    _refresh(lake)
    out, live = export_catalog(lake, tmp_path / "study.duckdb")
    assert live is None
    query = "SELECT visit_id, signage, entry_frame, exit_frame, scans_approach FROM visit_summary"
    script = (f"import duckdb, json; con = duckdb.connect({str(out)!r}, read_only=True); "
              f"print(duckdb.__version__); print(json.dumps(con.execute({query!r}).fetchall()))")
    done = subprocess.run([str(old_duckdb), "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    version, rows = done.stdout.splitlines()
    assert version == OLD_DUCKDB
    here = duckdb.connect(str(out), read_only=True).execute(query).fetchall()
    assert [tuple(r) for r in json.loads(rows)] == here and here[0][1] == "stop_sign"


def test_a_view_over_a_table_empty_at_export_finds_later_files(tmp_path):
    lake = _study(tmp_path / "lake")
    out, _ = export_catalog(lake, tmp_path / "study.duckdb")
    assert duckdb.connect(str(out), read_only=True).execute(
        "SELECT count(*) FROM turns").fetchone() == (0,)
    _write(lake, "turns", [{"turn_no": 1, "direction": "left", "start_frame": 140,
                            "peak_frame": 155, "end_frame": 170}])
    assert duckdb.connect(str(out), read_only=True).execute(
        "SELECT count(*), min(direction) FROM turns").fetchone() == (1, "left")
    assert lake.files("turns")[0].name != "_schema.parquet"  # the lake's own listing skips it
