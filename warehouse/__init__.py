"""The lake: table specs, partitioned Parquet I/O, runs, catalog and DuckDB connection."""

from drivelake.warehouse.catalog import export_catalog
from drivelake.warehouse.connect import connect, connection_mode, records
from drivelake.warehouse.lake import Lake, LakeError, LakeLocked, resolve_root
from drivelake.warehouse.runs import RunLog, params_hash
from drivelake.warehouse.schemas import TABLES, TableSpec, spec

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
