"""`drivelake mark propose`: intersections along the drives, proposed from an OSM extract.

Junctions (maps/junctions.py) with a node within `buffer_m` of a drive's usable GPS track
become proposed marks, each with its evidence: the OSM node ids, arm count and geometry class,
the control tags within `control_m` (and `osm_control` in the lake's signage words), the road
classes and names, and how many drives pass it. Everything metric is computed in the study
region's UTM zone. The marks file is what `mark import` reads and QGIS edits.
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

from drivelake.maps.crs import WGS84, local_crs
from drivelake.maps.junctions import MERGE_M, find_junctions, merge_slip_lanes
from drivelake.maps.osm import OsmError, read_roads
from drivelake.warehouse import Lake, connect

BUFFER_M: Final = 30.0  # GPS noise, outliers and a wide Y turn put a track 20+ m off the node
CONTROL_M: Final = 30.0
WRITERS: Final = {".geojson": "GeoJSON", ".json": "GeoJSON", ".gpkg": "GPKG"}


def drive_tracks(lake: Lake) -> pl.DataFrame:
    """Each drive's usable fixes in order (participant_id, drive_id, lon_deg, lat_deg)."""
    return connect(lake).sql("""SELECT participant_id, drive_id, lon_deg, lat_deg
                                FROM waypoints WHERE usable AND lat_deg IS NOT NULL
                                ORDER BY participant_id, drive_id, seq""").pl()


def _osm_control(tags: list[str]) -> str:
    """The control tags in the words of visit_summary.signage."""
    if "traffic_signals" in tags:
        return "traffic_light"
    if "stop" in tags or "stop=all" in tags:
        return "stop_sign"
    return "give_way" if "give_way" in tags else "none"


def _track_lines(tracks: pl.DataFrame, to_local: Transformer) -> np.ndarray:
    """One projected line per drive with two or more fixes."""
    x, y = to_local.transform(tracks["lon_deg"].to_numpy(), tracks["lat_deg"].to_numpy())
    drive = (tracks["participant_id"] + "/" + tracks["drive_id"]).to_numpy()
    _, first, counts = np.unique(drive, return_index=True, return_counts=True)
    order = np.argsort(first)
    starts, sizes = first[order], counts[order]
    lines = [shapely.linestrings(np.column_stack([x[s:s + n], y[s:s + n]]))
             for s, n in zip(starts, sizes, strict=True) if n >= 2]
    return np.array(lines, dtype=object)


def propose_marks(osm: str | os.PathLike, tracks: pl.DataFrame | None = None,
                  buffer_m: float = BUFFER_M, merge_m: float = MERGE_M,
                  control_m: float = CONTROL_M) -> gpd.GeoDataFrame:
    """Proposed marks (EPSG:4326 points) from `osm`, along `tracks` (drive_tracks' columns)
    where given, else every junction of the extract. OsmError names the file where it cannot
    be read or covers none of the drives."""
    roads = read_roads(osm)
    ids = np.fromiter(roads.node_lon_lat, dtype=np.int64)
    lon_lat = np.array(list(roads.node_lon_lat.values()))
    basis = (tracks["lon_deg"].to_numpy(), tracks["lat_deg"].to_numpy()) if tracks is not None \
        and tracks.height else (lon_lat[:, 0], lon_lat[:, 1])
    crs = local_crs(*basis)
    to_local = Transformer.from_crs(WGS84, crs, always_xy=True)
    x, y = to_local.transform(lon_lat[:, 0], lon_lat[:, 1])
    xy = dict(zip(ids.tolist(), zip(x.tolist(), y.tolist(), strict=True), strict=True))
    keep, lines = None, None
    if tracks is not None:
        if tracks.height == 0:
            raise OsmError(f"{roads.path}: no usable GPS fixes to propose marks along")
        lines = _track_lines(tracks, to_local)
        near = shapely.STRtree(lines).query(shapely.points(np.column_stack([x, y])),
                                            predicate="dwithin", distance=buffer_m)[0]
        keep = set(ids[np.unique(near)].tolist())
        if not keep:
            lon0, lat0, lon1, lat1 = roads.bounds()
            raise OsmError(f"{roads.path}: no road of the extract (lon {lon0:.3f}..{lon1:.3f}, "
                           f"lat {lat0:.3f}..{lat1:.3f}) lies within {buffer_m:g} m of the "
                           f"lake's {tracks.height} fixes: it does not cover the drives")
    # a ramp leaving a motorway at a shallow angle has two arms once merged: not a junction
    junctions = merge_slip_lanes([j for j in find_junctions(roads, xy, keep, merge_m)
                                  if j.arms >= 3], roads)
    centres = shapely.points([(j.x_m, j.y_m) for j in junctions])
    tags_near: list[list[str]] = [[] for _ in junctions]
    if roads.controls and junctions:
        cx, cy = to_local.transform([c[1] for c in roads.controls], [c[2] for c in roads.controls])
        hit_j, hit_c = shapely.STRtree(shapely.points(np.column_stack([cx, cy]))).query(
            centres, predicate="dwithin", distance=control_m)
        for j, c in zip(hit_j, hit_c, strict=True):
            tags_near[j].extend(roads.controls[c][3])
    passes = np.zeros(len(junctions), dtype=np.int64)
    if lines is not None and junctions:
        hit_j, hit_t = shapely.STRtree(lines).query(centres, predicate="dwithin",
                                                    distance=buffer_m + merge_m)
        pairs = np.unique(np.column_stack([hit_j, hit_t]), axis=0)
        passes = np.bincount(pairs[:, 0], minlength=len(junctions)) if pairs.size else passes
    frame = gpd.GeoDataFrame({
        "mark_id": [f"osm{j.node_ids[0]}" for j in junctions],
        "label": [" & ".join(j.names[:3]) or None for j in junctions],
        "osm_node_ids": [";".join(map(str, j.node_ids + j.slip_lane_ids)) for j in junctions],
        "arms": [j.arms for j in junctions],
        "geometry_class": [j.geometry_class for j in junctions],
        "osm_control": [_osm_control(t) for t in tags_near],
        "control_tags": [";".join(sorted(set(t))) for t in tags_near],
        "road_classes": [";".join(j.road_classes) for j in junctions],
        "n_passes": passes.tolist(),
    }, geometry=gpd.GeoSeries(centres, crs=crs)).to_crs(WGS84)
    return frame.sort_values("mark_id", ignore_index=True)


def write_marks(marks: gpd.GeoDataFrame, out: str | os.PathLike) -> Path:
    """GeoJSON or GeoPackage by the suffix, else CSV with lat/lon columns (all `mark import`
    reads)."""
    out = Path(out)
    driver = WRITERS.get(out.suffix.lower())
    tmp = out.with_name(f".{out.stem}.tmp{out.suffix}")  # GDAL drivers go by the suffix
    if driver:
        tmp.unlink(missing_ok=True)
        marks.to_file(tmp, driver=driver, **({"layer": "marks"} if driver == "GPKG" else {}))
    else:
        table = pl.from_pandas(marks.drop(columns="geometry")).with_columns(
            pl.Series("lat", marks.geometry.y.to_numpy()),
            pl.Series("lon", marks.geometry.x.to_numpy()))
        table.write_csv(tmp)
    os.replace(tmp, out)
    return out
