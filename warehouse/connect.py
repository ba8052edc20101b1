"""DuckDB access to the lake: one view per table, then every `sql/*.sql` file in order."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any, Final

import duckdb
import pyarrow as pa

from warehouse.lake import Lake
from warehouse.params import Param, load_params, params_file
from warehouse.schemas import TABLES, TableSpec

_DUCK_TYPES = {
    pa.string(): "VARCHAR", pa.int64(): "BIGINT", pa.int32(): "INTEGER", pa.int16(): "SMALLINT",
    pa.float64(): "DOUBLE", pa.float32(): "FLOAT", pa.bool_(): "BOOLEAN", pa.date32(): "DATE",
    pa.timestamp("us", tz="UTC"): "TIMESTAMPTZ", pa.timestamp("us"): "TIMESTAMP",
    pa.list_(pa.string()): "VARCHAR[]",
}


def _duck_type(arrow_type: pa.DataType) -> str:
    try:
        return _DUCK_TYPES[arrow_type]
    except KeyError:
        raise TypeError(f"no DuckDB type declared for {arrow_type}") from None


def _quote(path: str) -> str:
    return "'" + path.replace("'", "''") + "'"


def _table_view_sql(lake: Lake, table_spec: TableSpec, con: duckdb.DuckDBPyConnection) -> str:
    """SELECT of the declared columns, typed, from the table's files (or an empty typed set)."""
    if not lake.files(table_spec.name):
        cols = ", ".join(f"CAST(NULL AS {_duck_type(f.type)}) AS {f.name}" for f in table_spec.schema)
        return f"SELECT {cols} WHERE false"
    hive = "true" if table_spec.per_drive else "false"
    scan = (f"read_parquet({_quote(lake.table_glob(table_spec.name))}, "
            f"hive_partitioning={hive}, union_by_name=true)")
    present = {row[0] for row in con.execute(f"DESCRIBE SELECT * FROM {scan}").fetchall()}
    cols = ", ".join(
        f.name if f.name in present else f"CAST(NULL AS {_duck_type(f.type)}) AS {f.name}"
        for f in table_spec.schema)
    return f"SELECT {cols} FROM {scan}"


def sql_files() -> list[tuple[str, str]]:
    """(name, text) of the packaged `sql/*.sql` files in file-name order."""
    folder = resources.files("sql")
    names = sorted(p.name for p in folder.iterdir() if p.name.endswith(".sql"))
    return [(n, folder.joinpath(n).read_text()) for n in names]


def define_params(con: duckdb.DuckDBPyConnection, params: list[Param]) -> None:
    """The `params` table and the `param(name)` macro the SQL views read."""
    con.execute("CREATE OR REPLACE TABLE params (name VARCHAR PRIMARY KEY, value DOUBLE, "
                "unit VARCHAR, description VARCHAR, source VARCHAR)")
    con.executemany("INSERT INTO params VALUES (?, ?, ?, ?, ?)",
                    [(p.name, p.value, p.unit, p.description, p.source) for p in params])
    con.execute("CREATE OR REPLACE MACRO param(n) AS (SELECT value FROM params WHERE name = n)")


def define_views(con: duckdb.DuckDBPyConnection, lake: Lake,
                 params: str | os.PathLike | None = None, live: bool = True) -> None:
    """Create the params, the table views and then the layered SQL views on `con`.

    Unless `live`, each file's heavy views are materialized before the next file binds to them
    (both the binding and the queries of later layers then stay cheap).
    """
    define_params(con, load_params(params_file(lake.root, params)))
    for table_spec in TABLES.values():
        con.execute(f"CREATE OR REPLACE VIEW {table_spec.name} AS "
                    f"{_table_view_sql(lake, table_spec, con)}")
    for name, text in sql_files():
        try:
            con.execute(text)
            if not live:
                materialize(con, [v for v in MATERIALIZED if _defines(text, v)])
        except duckdb.Error as exc:
            raise RuntimeError(f"sql/{name}: {exc}") from exc


def _defines(sql_text: str, view: str) -> bool:
    return f"CREATE OR REPLACE VIEW {view} AS" in sql_text


# Intermediate views that later views read many times, in dependency order. DuckDB inlines a
# view wherever it is named, so without this `visit_summary` recomputes `visits` ~8 times.
MATERIALIZED: Final = ("stg_drive_keys", "stg_scene_odometer", "stg_odometer_blocks", "stg_passes", "visits", "halts", "visit_sign_detections",
                       "visit_stop_sign_track", "visit_signage", "visit_maneuver", "visit_stopline", "visit_light_density",
                       "visit_light_arrays", "bounds",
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


def connect(lake: str | os.PathLike | Lake | None = None,
            params: str | os.PathLike | None = None,
            live: bool = False) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB connection over the lake's Parquet files with every view defined.

    `params`: a TOML file of parameter overrides (else $DRIVELAKE_PARAMS, else
    <lake>/params.toml, else the paper's defaults). The heavy intermediate views are computed
    once at connect time (a snapshot of the lake and the parameters); `live=True` keeps every
    view live instead (slower queries, but an UPDATE of `params` takes effect at once).
    """
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    con = duckdb.connect()
    con.execute("SET TimeZone = 'UTC'")
    con.execute("SET parquet_metadata_cache = true")
    define_views(con, lake, params, live)
    return con


def records(con: duckdb.DuckDBPyConnection, query: str,
            params: list[Any] | dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """A query's rows as dicts keyed by column name."""
    relation = con.execute(query, params or [])
    names = [d[0] for d in relation.description]
    return [dict(zip(names, row, strict=True)) for row in relation.fetchall()]


def export_catalog(lake: str | os.PathLike | Lake | None, out_file: str | os.PathLike,
                   params: str | os.PathLike | None = None) -> Path:
    """Write a DuckDB database file holding only views over the lake (absolute paths).

    The duckdb CLI, DBeaver or R can open it; re-export after new tables first get data.
    """
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    out = Path(out_file).resolve()
    tmp = out.with_name(f".{out.name}.tmp")
    for stale in (tmp, Path(str(tmp) + ".wal")):
        stale.unlink(missing_ok=True)
    con = duckdb.connect(str(tmp))
    try:
        define_views(con, lake, params)
    finally:
        con.close()
    os.replace(tmp, out)
    return out
