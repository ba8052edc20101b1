"""`drivelake catalog export`: a DuckDB database file of views over the lake, for other clients.

The file is written in DuckDB's v1.0.0 storage format, which every DuckDB from 1.0 on opens
(the R and Java drivers, DBeaver, notebooks that bundle 1.x). It holds the parameters, the
macros and views only; the data stay in the lake's Parquet files, named by absolute paths.
Each table (and derived view) gets an empty `_schema.parquet` in its folder that its glob
matches, so a view exported while its table was empty still finds the files that arrive later.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import duckdb

from drivelake.warehouse.connect import define_views, live_reason, set_mode
from drivelake.warehouse.derive import DERIVED_VIEWS, derived_dir, derived_scan_glob, schema_path
from drivelake.warehouse.lake import Lake, write_parquet_atomic
from drivelake.warehouse.params import load_params, params_file
from drivelake.warehouse.schemas import TABLES

STORAGE_VERSION: Final = "v1.0.0"
READABLE_BY: Final = "DuckDB 1.0 and later"


def _write_schema_files(lake: Lake) -> None:
    for table_spec in TABLES.values():
        path = schema_path(lake.table_dir(table_spec.name), table_spec.per_drive)
        write_parquet_atomic(table_spec.schema.empty_table(), path)
    con = duckdb.connect()
    for view in DERIVED_VIEWS:
        if glob := derived_scan_glob(lake, view):
            empty = con.sql(f"SELECT * FROM read_parquet('{glob}', hive_partitioning=false) "
                            f"LIMIT 0").to_arrow_table()
            write_parquet_atomic(empty, schema_path(derived_dir(lake) / view, True))


def export_catalog(lake: str | os.PathLike | Lake | None, out_file: str | os.PathLike,
                   params: str | os.PathLike | None = None) -> tuple[Path, str | None]:
    """Write the catalog file; returns its path and why its views compute live (None where
    they read the derived tables)."""
    lake = (lake if isinstance(lake, Lake) else Lake(lake)).require()
    chosen = load_params(params_file(lake.root, params))
    reason = live_reason(lake, chosen)
    with lake.writer():
        _write_schema_files(lake)
    out = Path(out_file).resolve()
    tmp = out.with_name(f".{out.name}.tmp")
    for stale in (tmp, Path(str(tmp) + ".wal")):
        stale.unlink(missing_ok=True)
    con = duckdb.connect()
    try:
        con.execute(f"ATTACH '{tmp}' AS catalog (STORAGE_VERSION '{STORAGE_VERSION}')")
        con.execute("USE catalog")
        define_views(con, lake, chosen, derived=reason is None, persistent=True)
        set_mode(con, "derived" if reason is None else "live", reason)
        con.execute("USE memory")
        con.execute("DETACH catalog")
    finally:
        con.close()
    os.replace(tmp, out)
    return out, reason
