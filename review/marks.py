"""The marks page's data: the study's roads and tracks, proposed and imported marks, and the
reviewed marks file it writes.

The reviewed file is GeoJSON that `drivelake mark import` reads: one Point feature per kept
mark (`decision` accepted, moved or added; `reviewed_by`, `reviewed_at`) and, as a foreign
member `drivelake`, who saved it when and the rejected proposals with their reasons (so a
rejected mark stays rejected on the next visit to the page and is never imported).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final

import numpy as np
import polars as pl

from drivelake.review.files import revision, save_if_unchanged
from drivelake.warehouse import Lake, connect, records

DECISIONS: Final = ("accepted", "moved", "added")
MARGIN_M: Final = 300.0  # roads drawn this far beyond the tracks' extent
EVIDENCE: Final = ("label", "osm_control", "osm_node_ids", "arms", "geometry_class",
                   "control_tags", "road_classes", "n_passes")


class MarksPageError(ValueError):
    """A save the page cannot make; the message says why (shown in the page and logged)."""


@dataclass(frozen=True)
class MarksSources:
    lake: Lake
    out: Path  # the reviewed marks file
    osm: Path | None  # the study's OSM extract: the base map
    proposed: Path | None  # `mark propose`'s output


def tracks(lake: Lake) -> list[dict[str, Any]]:
    """Each drive's cleaned track as lines (split where a home zone removed fixes)."""
    rows = connect(lake).sql("""
        SELECT drive_id, track_part, list([lon_deg, lat_deg] ORDER BY ts_utc) AS coords
        FROM int_track WHERE lat_deg IS NOT NULL GROUP BY ALL ORDER BY ALL""").fetchall()
    return [{"type": "Feature", "properties": {"drive_id": d},
             "geometry": {"type": "LineString", "coordinates": c}}
            for d, _part, c in rows if len(c) > 1]


def _extent(lines: list[dict[str, Any]]) -> tuple[float, float, float, float] | None:
    if not lines:
        return None
    xy = np.array([p for f in lines for p in f["geometry"]["coordinates"]])
    lat = float(np.mean(xy[:, 1]))
    dlat = MARGIN_M / 111_320.0
    dlon = dlat / max(0.1, math.cos(math.radians(lat)))
    return (xy[:, 0].min() - dlon, xy[:, 1].min() - dlat, xy[:, 0].max() + dlon,
            xy[:, 1].max() + dlat)


def roads(osm: Path, near: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The extract's drivable ways as lines, those with a node near the tracks (all of them
    where there are no tracks). OsmError names the file where it cannot be read."""
    from drivelake.maps.osm import read_roads

    found = read_roads(osm)
    box = _extent(near)
    out = []
    for way in found.ways:
        coords = [found.node_lon_lat[n] for n in way.node_ids if n in found.node_lon_lat]
        if len(coords) < 2:
            continue
        if box and not any(box[0] <= x <= box[2] and box[1] <= y <= box[3] for x, y in coords):
            continue
        out.append({"type": "Feature", "properties": {"highway": way.highway, "name": way.name},
                    "geometry": {"type": "LineString", "coordinates": coords}})
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    return value.item() if isinstance(value, np.generic) else value


def proposals(path: Path) -> list[dict[str, Any]]:
    """`mark propose`'s marks with their evidence (GeoJSON, GeoPackage or CSV)."""
    if path.suffix.lower() in (".geojson", ".json", ".gpkg"):
        import geopandas as gpd

        frame = gpd.read_file(path)
        rows = [{"mark_id": str(r["mark_id"]), "lat": float(r.geometry.y),
                 "lon": float(r.geometry.x),
                 **{k: _plain(r[k]) for k in EVIDENCE if k in frame.columns}}
                for _i, r in frame.iterrows()]
    else:
        rows = [{**{k: r.get(k) for k in EVIDENCE if k in r}, "mark_id": str(r["mark_id"]),
                 "lat": float(r["lat"]), "lon": float(r["lon"])}
                for r in pl.read_csv(path).to_dicts()]
    return rows


def imported(lake: Lake) -> list[dict[str, Any]]:
    return records(connect(lake), """SELECT mark_id, lat_deg AS lat, lon_deg AS lon, label,
                                            osm_control, source_file FROM marks ORDER BY mark_id""")


def reviewed(out: Path) -> dict[str, Any]:
    """The reviewed file as the page needs it: kept marks and rejected ids."""
    if not out.exists():
        return {"marks": [], "rejected": []}
    try:
        doc = json.loads(out.read_text())
        marks = [{**f["properties"], "lon": f["geometry"]["coordinates"][0],
                  "lat": f["geometry"]["coordinates"][1]} for f in doc["features"]]
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise MarksPageError(f"{out}: not a reviewed marks file ({exc})") from None
    return {"marks": marks, "rejected": doc.get("drivelake", {}).get("rejected", [])}


def _checked(mark: dict[str, Any]) -> dict[str, Any]:
    mark_id = str(mark.get("mark_id") or "").strip()
    if not mark_id:
        raise MarksPageError("a mark has no id")
    try:
        lat, lon = float(mark["lat"]), float(mark["lon"])
    except (KeyError, TypeError, ValueError):
        raise MarksPageError(f"mark {mark_id!r}: lat/lon missing or not numbers") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise MarksPageError(f"mark {mark_id!r}: lat {lat}, lon {lon} is not on Earth")
    if mark.get("decision") not in DECISIONS:
        raise MarksPageError(f"mark {mark_id!r}: decision must be one of {', '.join(DECISIONS)}")
    return {**mark, "mark_id": mark_id, "lat": lat, "lon": lon}


def save_reviewed(out: Path, marks: list[dict[str, Any]], rejected: list[dict[str, Any]],
                  reviewer: str, base_revision: str) -> str:
    """Write the reviewed file (atomically, refused if it changed since `base_revision`);
    a mark keeps its earlier `reviewed_by/at` unless this save changed it."""
    if not reviewer.strip():
        raise MarksPageError("say who you are (the reviewer's name) before saving")
    kept = [_checked(m) for m in marks]
    ids = [m["mark_id"] for m in kept]
    if len(set(ids)) != len(ids):
        twice = sorted({i for i in ids if ids.count(i) > 1})
        raise MarksPageError(f"mark ids appear twice: {', '.join(twice)}")
    before = {m["mark_id"]: m for m in reviewed(out)["marks"]}
    now = datetime.now(UTC).isoformat(timespec="seconds")
    features = []
    for m in kept:
        old = before.get(m["mark_id"])
        same = old is not None and all(old.get(k) == m.get(k)
                                       for k in ("lat", "lon", "decision", "label"))
        props = {k: m.get(k) for k in ("mark_id", *EVIDENCE, "decision") if m.get(k) is not None}
        props["reviewed_by"] = old["reviewed_by"] if same else reviewer
        props["reviewed_at"] = old["reviewed_at"] if same else now
        features.append({"type": "Feature", "properties": props,
                         "geometry": {"type": "Point", "coordinates": [m["lon"], m["lat"]]}})
    doc = {"type": "FeatureCollection", "features": features,
           "drivelake": {"saved_by": reviewer, "saved_at": now,
                         "rejected": [{"mark_id": str(r["mark_id"]),
                                       "reason": r.get("reason") or None} for r in rejected]}}
    return save_if_unchanged(out, json.dumps(doc, indent=1).encode(), base_revision)


def page_data(src: MarksSources) -> dict[str, Any]:
    """Everything the marks page draws; `problems` are shown in the page."""
    from drivelake.maps.osm import OsmError

    problems: list[str] = []
    lines = tracks(src.lake)
    base: list[dict[str, Any]] = []
    if src.osm is None:
        problems.append("no OSM extract given (drivelake review --osm FILE): roads not drawn")
    elif not src.osm.exists():
        problems.append(f"{src.osm}: OSM extract not found: roads not drawn")
    else:
        try:
            base = roads(src.osm, lines)
        except OsmError as exc:
            problems.append(f"{exc}: roads not drawn")
    proposed: list[dict[str, Any]] = []
    if src.proposed is not None:
        try:
            proposed = proposals(src.proposed)
        except (OSError, ValueError, KeyError, RuntimeError, pl.exceptions.PolarsError) as exc:
            problems.append(f"{src.proposed}: proposed marks unreadable ({exc})")
    return {"roads": base, "tracks": lines, "proposed": proposed, "imported": imported(src.lake),
            "reviewed": reviewed(src.out), "revision": revision(src.out), "file": str(src.out),
            "problems": problems}
