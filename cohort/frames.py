"""The lake's views and tables as polars DataFrames, each row beside its participant's group."""

from __future__ import annotations

import os
from typing import Final

import duckdb
import polars as pl

from drivelake.warehouse import Lake, connect

# visit_scan_metrics' per-visit measures a study compares (sql/090_marts.sql)
METRICS: Final = ("scans", "scans_left", "scans_right", "max_deg", "max_left_deg",
                  "max_right_deg", "first_scan_s", "beyond_threshold_s", "pose_coverage")
ZONES: Final = ("approach", "inside", "near_entry")
GROUP_COLUMNS: Final = ("group_label", "field_loss_side")


def known_relations(con: duckdb.DuckDBPyConnection) -> set[str]:
    """Every view and table the connection defines."""
    rows = con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal "
                       "UNION SELECT table_name FROM duckdb_tables()").fetchall()
    return {r[0] for r in rows}


def frame(view: str, lake: str | os.PathLike | Lake | None = None,
          con: duckdb.DuckDBPyConnection | None = None, where: str | None = None) -> pl.DataFrame:
    """View or table `view` (optionally filtered by the SQL condition `where`) as a polars
    DataFrame; where it has participant_id but no group, the participants table's group_label
    and field_loss_side are joined (NULL for a participant not listed there)."""
    con = con or connect(lake)
    if view not in known_relations(con):
        raise KeyError(f"no view or table {view!r} in the lake "
                       "(`drivelake sql 'SHOW ALL TABLES'` lists them)")
    query = f"SELECT * FROM {view}" + (f" WHERE {where}" if where else "")
    data = con.sql(query).pl()
    if "participant_id" in data.columns and not set(GROUP_COLUMNS) & set(data.columns):
        groups = con.sql(f"SELECT participant_id, {', '.join(GROUP_COLUMNS)} "
                         "FROM participants").pl()
        data = data.join(groups, on="participant_id", how="left")
    return data
