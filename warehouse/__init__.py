"""The lake: table specs, partitioned Parquet I/O, runs, catalog and DuckDB connection."""

from warehouse.catalog import export_catalog
from warehouse.connect import connect, connection_mode, records
from warehouse.lake import Lake, LakeError, LakeLocked, resolve_root
from warehouse.runs import RunLog, params_hash
from warehouse.schemas import TABLES, TableSpec, spec

__all__ = [
           "TABLES",
           "Lake",
           "LakeError",
           "LakeLocked",
           "RunLog",
           "records",
           "TableSpec",
           "connect",
           "connection_mode",
           "export_catalog",
           "params_hash",
           "resolve_root",
           "spec",
]
