"""DuckDB access to the lake: one view per table, then every `sql/*.sql` file in order."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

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
                 params: str | os.PathLike | None = None) -> None:
    """Create the params, the table views and then the layered SQL views on `con`."""
    define_params(con, load_params(params_file(lake.root, params)))
    for table_spec in TABLES.values():
        con.execute(f"CREATE OR REPLACE VIEW {table_spec.name} AS "
                    f"{_table_view_sql(lake, table_spec, con)}")
    for name, text in sql_files():
        try:
            con.execute(text)
        except duckdb.Error as exc:
            raise RuntimeError(f"sql/{name}: {exc}") from exc


def connect(lake: str | os.PathLike | Lake | None = None,
            params: str | os.PathLike | None = None) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB connection over the lake's Parquet files with every view defined.

    `params`: a TOML file of parameter overrides (else $DRIVELAKE_PARAMS, else
    <lake>/params.toml, else the paper's defaults).
    """
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    con = duckdb.connect()
    con.execute("SET TimeZone = 'UTC'")
    define_views(con, lake, params)
    return con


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
