"""The lake: table specs, partitioned Parquet I/O, runs, catalog and DuckDB connection."""

from warehouse.connect import connect, export_catalog, records
from warehouse.lake import Lake, LakeLocked, resolve_root
from warehouse.runs import RunLog, params_hash
from warehouse.schemas import TABLES, TableSpec, spec

__all__ = [
           "TABLES",
           "Lake",
           "LakeLocked",
           "RunLog",
           "records",
           "TableSpec",
           "connect",
           "export_catalog",
           "params_hash",
           "resolve_root",
           "spec",
]
