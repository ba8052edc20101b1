"""DuckDB access to the lake: one view per table, then every `sql/*.sql` file in order.

Where the derived tables are current (`warehouse.derive`), the per-drive views read them:
the compacted files where refresh's manifest stands (`connect()` then costs about the same for
1 drive as for 10,000), else each drive's files once every drive's stamps are checked.
Otherwise, or with parameters other than the lake's, the views are computed live and the
connection says so (`connection_mode`).
"""

from __future__ import annotations

import datetime as dt
import os
from importlib import resources
from typing import Any, Final

import duckdb
import pyarrow as pa

from drivelake.warehouse.derive import (
    DERIVED_VIEWS,
    DriveKey,
    compact_glob,
    derived_scan_glob,
    manifest_current,
    schema_path,
    sql_statements,
    stale_drives,
    statement_view,
)
from drivelake.warehouse.lake import Lake
from drivelake.warehouse.params import Param, load_params, params_file
from drivelake.warehouse.schemas import TABLES, TableSpec

_DUCK_TYPES = {
    pa.string(): "VARCHAR", pa.int64(): "BIGINT", pa.int32(): "INTEGER", pa.int16(): "SMALLINT",
    pa.float64(): "DOUBLE", pa.float32(): "FLOAT", pa.bool_(): "BOOLEAN", pa.date32(): "DATE",
    pa.timestamp("us", tz="UTC"): "TIMESTAMPTZ", pa.timestamp("us"): "TIMESTAMP",
    pa.list_(pa.string()): "VARCHAR[]",
}
# where the lake's files stand in for the views: `derived` (the per-drive tables), `live`
CONNECTION_MODE: Final = "drivelake_connection"


def _duck_type(arrow_type: pa.DataType) -> str:
    try:
        return _DUCK_TYPES[arrow_type]
    except KeyError:
        raise TypeError(f"no DuckDB type declared for {arrow_type}") from None


def _quote(path: str) -> str:
    return "'" + path.replace("'", "''") + "'"


def _empty_select(table_spec: TableSpec) -> str:
    cols = ", ".join(f"CAST(NULL AS {_duck_type(f.type)}) AS {f.name}" for f in table_spec.schema)
    return f"SELECT {cols} WHERE false"


def _typed_select(table_spec: TableSpec, scan: str, con: duckdb.DuckDBPyConnection) -> str:
    """The declared columns, typed, from `scan` (NULL for columns its files lack)."""
    present = {row[0] for row in con.execute(f"DESCRIBE SELECT * FROM {scan}").fetchall()}
    cols = ", ".join(
        f.name if f.name in present else f"CAST(NULL AS {_duck_type(f.type)}) AS {f.name}"
        for f in table_spec.schema)
    return f"SELECT {cols} FROM {scan}"


def _scan(glob: str, hive: bool = False, by_name: bool = True) -> str:
    """The files of a glob; `hive`: with the partition columns of the path (which lets a
    filter on participant skip other participants' files); `by_name`: files may differ in
    their columns (older writers), at the price of reading every file's schema to bind."""
    return (f"read_parquet({_quote(glob)}, hive_partitioning={str(hive).lower()}, "
            f"union_by_name={str(by_name).lower()})")


def _table_view_sql(lake: Lake, table_spec: TableSpec, con: duckdb.DuckDBPyConnection,
                    drive: DriveKey | None = None, persistent: bool = False) -> str:
    """SELECT of the declared columns, typed, from the table's files (or an empty typed set).

    `drive`: only that drive's rows (its one file; `runs` filtered). `persistent`: the glob
    also matches the table's schema file, so a view exported while the table was empty finds
    the files that arrive later.
    """
    if drive is not None and table_spec.per_drive:
        path = lake.drive_path(table_spec.name, drive.participant_id,
                               dt.date.fromisoformat(drive.drive_date), drive.drive_id)
        if not path.exists():
            return _empty_select(table_spec)
        return _typed_select(table_spec, _scan(str(path)), con)
    schema_file = schema_path(lake.table_dir(table_spec.name), table_spec.per_drive)
    if not lake.has_files(table_spec.name) and not (persistent and schema_file.exists()):
        return _empty_select(table_spec)
    uniform = lake.uniform(table_spec.name)
    scan = _scan(lake.table_glob(table_spec.name), table_spec.per_drive, by_name=not uniform)
    if uniform:  # every file has every declared column: nothing to look up
        select = f"SELECT {', '.join(table_spec.columns)} FROM {scan}"
    else:
        select = _typed_select(table_spec, scan, con)
    if drive is not None and table_spec.name == "runs":
        select += f" WHERE drive_id = {_quote(drive.drive_id)}"
    return select


def sql_files() -> list[tuple[str, str]]:
    """(name, text) of the packaged `sql/*.sql` files in file-name order."""
    folder = resources.files("drivelake.sql")
    names = sorted(p.name for p in folder.iterdir() if p.name.endswith(".sql"))
    return [(n, folder.joinpath(n).read_text()) for n in names]


def define_params(con: duckdb.DuckDBPyConnection, params: list[Param]) -> None:
    """The `params` table and the `param(name)` macro the SQL views read."""
    con.execute("CREATE OR REPLACE TABLE params (name VARCHAR PRIMARY KEY, value DOUBLE, "
                "unit VARCHAR, description VARCHAR, source VARCHAR)")
    con.executemany("INSERT INTO params VALUES (?, ?, ?, ?, ?)",
                    [(p.name, p.value, p.unit, p.description, p.source) for p in params])
    con.execute("CREATE OR REPLACE MACRO param(n) AS (SELECT value FROM params WHERE name = n)")


def define_views(con: duckdb.DuckDBPyConnection, lake: Lake, params: list[Param],
                 live: bool = True, drive: DriveKey | None = None,
                 derived: bool = False, persistent: bool = False,
                 compacted: bool = False) -> None:
    """Create the params, the table views and then the layered SQL views on `con`.

    `derived`: each per-drive view that has derived files reads them instead of its SQL (and
    the views after it bind to those files); `compacted`: their per-participant files.
    Otherwise, unless `live`, each file's heavy views
    are materialized before the next file binds to them (both the binding and the queries of
    later layers then stay cheap; binding the layers live takes DuckDB seconds). `drive`: the
    tables hold that drive alone (how the derived tables are computed). `persistent`: views
    for a database file (no temporary snapshots; each table's glob matches its schema file).
    """
    define_params(con, params)
    for table_spec in TABLES.values():
        con.execute(f"CREATE OR REPLACE VIEW {table_spec.name} AS "
                    f"{_table_view_sql(lake, table_spec, con, drive, persistent)}")
    for name, text in sql_files():
        try:
            if derived:
                _define_derived(con, lake, text, persistent, compacted)
                continue
            con.execute(text)
            if not live:
                materialize(con, [v for v in MATERIALIZED if _defines(text, v)])
        except duckdb.Error as exc:
            raise RuntimeError(f"sql/{name}: {exc}") from exc


def _define_derived(con: duckdb.DuckDBPyConnection, lake: Lake, text: str,
                    persistent: bool, compacted: bool) -> None:
    """One SQL file's statements, the per-drive views read from their derived files; the
    frame-level views (odometer, positions) stay live, so connecting reads no frame."""
    for statement in sql_statements(text):
        view = statement_view(statement)
        if view not in DERIVED_VIEWS:
            glob = None
        elif compacted:
            glob = compact_glob(lake, view)
        else:
            glob = derived_scan_glob(lake, view, persistent)
        if glob:
            # one SQL wrote every file of a view: one schema, bound from the first file
            con.execute(f"CREATE OR REPLACE VIEW {view} AS SELECT * FROM "
                        f"{_scan(glob, by_name=False)}")
            continue
        con.execute(statement)
        if view in DERIVED_VIEWS and not persistent:  # no files: an empty lake, cheap to snapshot
            materialize(con, [view])


def _defines(sql_text: str, view: str) -> bool:
    return f"CREATE OR REPLACE VIEW {view} AS" in sql_text


# Intermediate views that later views read many times, in dependency order. DuckDB inlines a
# view wherever it is named, so without this `visit_summary` recomputes `visits` ~8 times.
MATERIALIZED: Final = ("stg_drive_keys", "stg_scene_odometer", "int_odometer_blocks",
                       "int_passes", "visits", "halts", "int_sign_detections",
                       "int_stop_sign_track", "visit_signage", "visit_maneuver",
                       "visit_stopline", "int_light_density", "int_light_arrays", "bounds",
                       "head_scans", "visit_scans")


def materialize(con: duckdb.DuckDBPyConnection, names: list[str]) -> None:
    """Replace heavy intermediate views by snapshots of their rows under the same name.

    The snapshots are built with the joins' sides as the SQL writes them: the odometer lookups
    put the few probes on the build side, which DuckDB's estimates (blown up by the as-of
    joins) would otherwise swap for the millions of frames.
    """
    con.execute("SET disabled_optimizers = 'build_side_probe_side'")
    try:
        for name in names:
            con.execute(f"CREATE TEMP TABLE _m_{name} AS SELECT * FROM {name}")
            con.execute(f"DROP VIEW {name}")
            con.execute(f"CREATE VIEW {name} AS SELECT * FROM _m_{name}")
    finally:
        con.execute("RESET disabled_optimizers")


def set_mode(con: duckdb.DuckDBPyConnection, mode: str, reason: str | None) -> None:
    con.execute(f"CREATE OR REPLACE TABLE {CONNECTION_MODE} AS SELECT ? AS mode, ? AS reason",
                [mode, reason])


def connection_mode(con: duckdb.DuckDBPyConnection) -> tuple[str, str | None]:
    """('derived', None), or ('live', why the views are computed on this connection)."""
    return con.execute(f"SELECT mode, reason FROM {CONNECTION_MODE}").fetchall()[0]


def live_reason(lake: Lake, params: list[Param]) -> str | None:
    """Why the derived tables cannot stand in for the views; None where they can."""
    if [p.value for p in params] != [p.value for p in load_params(params_file(lake.root))]:
        return "parameters differ from the lake's: every view computed live"
    stale = stale_drives(lake, params)
    if stale:
        return (f"{len(stale)} drive(s) with derived tables out of date (e.g. "
                f"{stale[0].drive_id}; `drivelake process` refreshes them): computed live")
    return None


def connect(lake: str | os.PathLike | Lake | None = None,
            params: str | os.PathLike | None = None,
            live: bool = False) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB connection over the lake's Parquet files with every view defined.

    `params`: a TOML file of parameter overrides (else $DRIVELAKE_PARAMS, else
    <lake>/params.toml, else the paper's defaults). The per-drive views read the derived
    tables where they are current for these parameters; otherwise the heavy views are
    computed at connect time (a snapshot), or, with `live=True`, kept live (slower queries,
    but an UPDATE of `params` takes effect at once). `connection_mode(con)` says which.
    """
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    chosen = load_params(params_file(lake.root, params))
    con = duckdb.connect()
    con.execute("SET TimeZone = 'UTC'")
    con.execute("SET parquet_metadata_cache = true")
    compacted = not live and manifest_current(lake, chosen)
    reason = ("live=True: every view computed on this connection" if live
              else None if compacted else live_reason(lake, chosen))
    define_views(con, lake, chosen, live=live, derived=reason is None, compacted=compacted)
    set_mode(con, "derived" if reason is None else "live", reason)
    return con


def records(con: duckdb.DuckDBPyConnection, query: str,
            params: list[Any] | dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """A query's rows as dicts keyed by column name."""
    relation = con.execute(query, params or [])
    names = [d[0] for d in relation.description]
    return [dict(zip(names, row, strict=True)) for row in relation.fetchall()]
