"""The lake's places as GeoDataFrames (EPSG:4326), for QGIS, geopandas and `export geo`.

    from drivelake.warehouse import geo
    geo.tracks(lake)   # one (multi)line per drive: the cleaned track, split at home zones
    geo.fixes(lake)    # every fix with a position, its flag and whether the views dropped it
    geo.marks(lake)    # the marks, with the map's control where known
    geo.visits(lake)   # each visit at its closest approach, with signage and manoeuvre
    geo.bounds(lake)   # each visit's entry and exit points (one row each)

Everything is read through the views, so what a home zone hides (ingest/privacy.py) stays
hidden: no fix, line or point falls inside one, and the zones themselves are never exported.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Final

import duckdb
import geopandas as gpd
import pandas as pd
import polars as pl
import shapely

from drivelake.maps.crs import WGS84
from drivelake.warehouse.connect import connect
from drivelake.warehouse.lake import Lake

Source = str | os.PathLike | Lake | duckdb.DuckDBPyConnection


def _con(source: Source) -> duckdb.DuckDBPyConnection:
    return source if isinstance(source, duckdb.DuckDBPyConnection) else connect(source)


def _points(frame: pl.DataFrame) -> gpd.GeoDataFrame:
    """Rows with lon_deg/lat_deg as points (the two columns dropped)."""
    geometry = gpd.points_from_xy(frame["lon_deg"].to_numpy(), frame["lat_deg"].to_numpy())
    return gpd.GeoDataFrame(frame.drop("lon_deg", "lat_deg").to_pandas(), geometry=geometry,
                            crs=WGS84)


def tracks(source: Source) -> gpd.GeoDataFrame:
    """One MultiLineString per drive: its cleaned fixes (outliers out) joined in time order, a
    new line wherever a home zone cut the track; the drive's date and length beside it."""
    fixes = _con(source).sql("""
        SELECT t.participant_id, t.drive_id, d.drive_date, d.dist_m, t.track_part,
               t.lon_deg, t.lat_deg
        FROM int_track t JOIN drives d USING (participant_id, drive_id)
        ORDER BY t.participant_id, t.drive_id, t.fix_no""").pl()
    rows, lines = [], []
    for (pid, drive_id), drive in fixes.group_by("participant_id", "drive_id",
                                                   maintain_order=True):
        parts = [shapely.linestrings(part.select("lon_deg", "lat_deg").to_numpy())
                 for _, part in drive.group_by("track_part", maintain_order=True)
                 if part.height >= 2]
        if parts:
            rows.append({"participant_id": pid, "drive_id": drive_id,
                         "drive_date": drive["drive_date"][0], "dist_m": drive["dist_m"][0],
                         "n_fixes": drive.height, "n_parts": len(parts)})
            lines.append(shapely.multilinestrings(parts))
    columns = ["participant_id", "drive_id", "drive_date", "dist_m", "n_fixes", "n_parts"]
    return gpd.GeoDataFrame(pd.DataFrame(rows, columns=columns),
                            geometry=gpd.GeoSeries(lines, crs=WGS84), crs=WGS84)


def fixes(source: Source) -> gpd.GeoDataFrame:
    """Every fix that has a position: the log's flag, `usable`, and `outlier` (usable but
    dropped by the views as off the line through its neighbours)."""
    return _points(_con(source).sql("""
        SELECT w.participant_id, w.drive_id, w.seq, w.ts_utc, w.flag, w.usable,
               w.usable AND t.fix_no IS NULL AS outlier, w.lon_deg, w.lat_deg
        FROM waypoints w
        LEFT JOIN int_track t ON t.participant_id = w.participant_id
             AND t.drive_id = w.drive_id AND t.ts_utc = w.ts_utc
        WHERE w.lat_deg IS NOT NULL
        ORDER BY w.participant_id, w.drive_id, w.seq""").pl())


def marks(source: Source) -> gpd.GeoDataFrame:
    return _points(_con(source).sql("""
        SELECT mark_id, label, osm_control, source_file, lon_deg, lat_deg
        FROM marks ORDER BY mark_id""").pl())


def visits(source: Source) -> gpd.GeoDataFrame:
    """Visits with a window, at the closest approach (where its frame has a position)."""
    return _points(_con(source).sql("""
        SELECT v.participant_id, v.drive_id, v.visit_id, v.mark_id, v.approach_m,
               v.closest_ts_utc, b.signage, b.maneuver, p.lon_deg, p.lat_deg
        FROM visits v
        LEFT JOIN bounds b USING (participant_id, drive_id, visit_id)
        JOIN frame_positions p ON p.participant_id = v.participant_id
             AND p.drive_id = v.drive_id AND p.frame = v.closest_frame
        WHERE v.reason IS NULL AND p.lat_deg IS NOT NULL
        ORDER BY v.visit_id""").pl())


def bounds(source: Source) -> gpd.GeoDataFrame:
    """Each visit's entry and exit (`bound`), at the frame the bounds chose, with its rule."""
    return _points(_con(source).sql("""
        WITH ends AS (
            SELECT participant_id, drive_id, visit_id, 'entry' AS bound, entry_frame AS frame,
                   entry_ts_utc AS ts_utc, entry_rule AS rule FROM bounds
            UNION ALL
            SELECT participant_id, drive_id, visit_id, 'exit', exit_frame, exit_ts_utc,
                   exit_rule FROM bounds)
        SELECT e.participant_id, e.drive_id, e.visit_id, e.bound, e.frame, e.ts_utc, e.rule,
               p.lon_deg, p.lat_deg
        FROM ends e JOIN frame_positions p USING (participant_id, drive_id, frame)
        WHERE p.lat_deg IS NOT NULL
        ORDER BY e.visit_id, e.bound""").pl())


LAYERS: Final[dict[str, Callable[[Source], gpd.GeoDataFrame]]] = {
    "tracks": tracks, "fixes": fixes, "marks": marks, "visits": visits, "bounds": bounds}


def layers(source: Source) -> dict[str, gpd.GeoDataFrame]:
    """Every layer, read on one connection."""
    con = _con(source)
    return {name: read(con) for name, read in LAYERS.items()}
