"""Layered DuckDB views over the lake tables, applied in file-name order by warehouse.connect."""
