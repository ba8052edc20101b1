"""`drivelake privacy suggest`: home zones proposed from where a participant's trips start and end.

A trip end is the first or last usable fix of a drive's GPS log, read from the raw drive
folders (so a home need never enter the lake) or from a lake's waypoints. A participant's ends
within `radius_m` of one another (chained) form a place; a place with at least `min_ends` ends
becomes a circular zone round the ends' median, wide enough to hold them all plus `margin_m`,
at least `radius_m`. The result is a zone file for `[privacy] zones` that a person checks.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import geopandas as gpd
import numpy as np
import polars as pl
import shapely
from pyproj import Transformer
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from drivelake.ingest.discover import discover
from drivelake.ingest.drivelog import DriveLogError, read_drive_log
from drivelake.maps.crs import WGS84, local_crs
from drivelake.warehouse import Lake, connect

RADIUS_M: Final = 200.0
MIN_ENDS: Final = 2
MARGIN_M: Final = 50.0


def ends_from_source(src: str | os.PathLike) -> tuple[pl.DataFrame, list[str]]:
    """Each drive's first and last usable fix from its raw log (participant_id, lon_deg,
    lat_deg), and one line per log that could not be read."""
    drives, _ = discover(src)
    rows, problems = [], []
    for drive in drives:
        if drive.log_file is None:
            continue
        try:
            fixes = [w for w in read_drive_log(drive.log_file).waypoints if w.usable]
        except DriveLogError as exc:
            problems.append(str(exc))
            continue
        rows += [{"participant_id": drive.participant_id, "lon_deg": w.lon_deg,
                  "lat_deg": w.lat_deg} for w in fixes[:1] + fixes[-1:]]
    return pl.DataFrame(rows, schema={"participant_id": pl.String, "lon_deg": pl.Float64,
                                      "lat_deg": pl.Float64}), problems


def ends_from_lake(lake: Lake) -> pl.DataFrame:
    """Each drive's first and last usable fix in the lake (none inside a zone already set)."""
    return connect(lake).sql("""
        WITH fixes AS (
            SELECT participant_id, drive_id, lon_deg, lat_deg,
                   row_number() OVER (PARTITION BY drive_id ORDER BY ts_utc, seq) AS first_no,
                   row_number() OVER (PARTITION BY drive_id ORDER BY ts_utc DESC, seq DESC)
                       AS last_no
            FROM waypoints WHERE usable AND lat_deg IS NOT NULL)
        SELECT participant_id, lon_deg, lat_deg FROM fixes WHERE first_no = 1 OR last_no = 1
        ORDER BY participant_id, drive_id, first_no""").pl()


def suggest_zones(ends: pl.DataFrame, radius_m: float = RADIUS_M, min_ends: int = MIN_ENDS,
                  margin_m: float = MARGIN_M) -> gpd.GeoDataFrame:
    """Circular zones (Point, radius_m) where a participant's trips often start or end."""
    zones = []
    for (pid,), group in ends.group_by("participant_id", maintain_order=True):
        lon, lat = group["lon_deg"].to_numpy(), group["lat_deg"].to_numpy()
        crs = local_crs(lon, lat)
        x, y = Transformer.from_crs(WGS84, crs, always_xy=True).transform(lon, lat)
        pts = shapely.points(np.column_stack([x, y]))
        a, b = shapely.STRtree(pts).query(pts, predicate="dwithin", distance=radius_m)
        graph = coo_matrix((np.ones(a.size), (a, b)), shape=(len(pts), len(pts)))
        _, label = connected_components(graph, directed=False)
        back = Transformer.from_crs(crs, WGS84, always_xy=True)
        for place in np.unique(label):
            members = label == place
            if members.sum() < min_ends:
                continue
            cx, cy = float(np.median(x[members])), float(np.median(y[members]))
            reach = float(np.hypot(x[members] - cx, y[members] - cy).max()) + margin_m
            zones.append({"participant_id": pid, "trip_ends": int(members.sum()),
                          "radius_m": round(max(radius_m, reach), 1),
                          "geometry": shapely.Point(*back.transform(cx, cy))})
    frame = gpd.GeoDataFrame(zones, columns=["participant_id", "trip_ends", "radius_m",
                                             "geometry"], geometry="geometry", crs=WGS84)
    frame = frame.sort_values(["participant_id", "trip_ends"], ascending=[True, False],
                              ignore_index=True)
    frame.insert(0, "zone_id", [f"{p}-place{k + 1}" for p, k in
                                zip(frame["participant_id"],
                                    frame.groupby("participant_id").cumcount(), strict=True)])
    return frame


def write_zone_file(zones: gpd.GeoDataFrame, out: str | os.PathLike) -> Path:
    """The zones as GeoJSON, written whole or not at all."""
    out = Path(out)
    tmp = out.with_name(f".{out.stem}.tmp.geojson")
    tmp.unlink(missing_ok=True)
    zones.to_file(tmp, driver="GeoJSON", layer=out.stem)
    os.replace(tmp, out)
    return out
