"""Intersection marks made by an annotator on a map: CSV, GeoJSON or GeoPackage -> `marks`.

CSV needs columns `mark_id` (or `id`), `lat`, `lon` and may have `label` and `osm_control`
(what the map says controls it, as `mark propose` writes). GeoJSON takes Point features with
`properties.mark_id`/`id`/`name` (else the feature id) and optional `properties.label` and
`properties.osm_control`; a GeoPackage (as QGIS saves one) the same columns in its `marks`
layer (or its only layer), in any CRS. Each imported file becomes one file of the table;
re-importing it replaces it; a mark id already taken by another import is an error.
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

import pyarrow as pa

from drivelake.ingest.cells import text_or_none
from drivelake.warehouse import Lake
from drivelake.warehouse.derive import refresh


class MarksError(ValueError):
    """A marks file that cannot be imported; the message names the file and the place."""


def _row(path: Path, where: str, mark_id: object, lat: object, lon: object,
         label: object, osm_control: object = None) -> dict[str, object]:
    try:
        lat_f, lon_f = float(lat), float(lon)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise MarksError(f"{path}: {where}: lat/lon {lat!r}, {lon!r} are not numbers") from None
    if not (-90 <= lat_f <= 90 and -180 <= lon_f <= 180):
        raise MarksError(f"{path}: {where}: lat/lon {lat_f}, {lon_f} out of range")
    if mark_id is None or not str(mark_id).strip():
        raise MarksError(f"{path}: {where}: mark has no id")
    return {"mark_id": str(mark_id).strip(), "lat_deg": lat_f, "lon_deg": lon_f,
            "label": text_or_none(label), "source_file": str(path.resolve()),
            "osm_control": text_or_none(osm_control)}


def _read_csv(path: Path) -> list[dict[str, object]]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        fields = {f.strip().lower(): f for f in reader.fieldnames or []}
        id_col = fields.get("mark_id") or fields.get("id")
        if not id_col or "lat" not in fields or "lon" not in fields:
            raise MarksError(f"{path}: header needs mark_id (or id), lat and lon; "
                             f"got {reader.fieldnames}")
        return [_row(path, f"line {n}", r[id_col], r[fields["lat"]], r[fields["lon"]],
                     r.get(fields.get("label", ""), None),
                     r.get(fields.get("osm_control", ""), None))
                for n, r in enumerate(reader, start=2)]


def _read_geojson(path: Path) -> list[dict[str, object]]:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise MarksError(f"{path}: not valid JSON ({exc})") from None
    features = data.get("features") if isinstance(data, dict) else None
    if not isinstance(features, list):
        raise MarksError(f"{path}: not a GeoJSON FeatureCollection")
    rows = []
    for n, feature in enumerate(features):
        geometry = (feature or {}).get("geometry") or {}
        if geometry.get("type") != "Point":
            raise MarksError(
                f"{path}: feature {n}: geometry is {geometry.get('type')!r}, not Point")
        lon, lat = (geometry.get("coordinates") or [None, None])[:2]
        props = feature.get("properties") or {}
        mark_id = props.get("mark_id") or props.get("id") or props.get("name") or feature.get("id")
        rows.append(_row(path, f"feature {n}", mark_id, lat, lon, props.get("label"),
                         props.get("osm_control")))
    return rows


def _read_gpkg(path: Path) -> list[dict[str, object]]:
    """The `marks` layer of a GeoPackage (else its only layer): Points, any CRS."""
    import geopandas as gpd
    import pyogrio

    try:
        layers = [name for name, _ in pyogrio.list_layers(path)]
        layer = "marks" if "marks" in layers else layers[0] if len(layers) == 1 else None
        if layer is None:
            raise MarksError(f"{path}: no layer named marks among {layers}")
        frame = gpd.read_file(path, layer=layer)
    except pyogrio.errors.DataSourceError as exc:
        raise MarksError(f"{path}: not a readable GeoPackage ({str(exc).splitlines()[0]})") \
            from None
    if frame.crs is not None:
        frame = frame.to_crs(4326)
    rows = []
    for n, feature in enumerate(frame.itertuples(index=False)):
        point = feature.geometry
        if point is None or point.geom_type != "Point":
            kind = None if point is None else point.geom_type
            raise MarksError(f"{path}: feature {n}: geometry is {kind!r}, not Point")
        mark_id = next((getattr(feature, k) for k in ("mark_id", "id", "name")
                        if text_or_none(getattr(feature, k, None))), None)
        rows.append(_row(path, f"feature {n}", mark_id, point.y, point.x,
                         getattr(feature, "label", None), getattr(feature, "osm_control", None)))
    return rows


def read_marks(path: str | Path) -> list[dict[str, object]]:
    path = Path(path)
    if not path.exists():
        raise MarksError(f"{path}: file not found")
    suffix = path.suffix.lower()
    reader = (_read_geojson if suffix in (".geojson", ".json") else
              _read_gpkg if suffix == ".gpkg" else _read_csv)
    rows = reader(path)
    if not rows:
        raise MarksError(f"{path}: no marks")
    seen: set[str] = set()
    for row in rows:
        if row["mark_id"] in seen:
            raise MarksError(f"{path}: mark id {row['mark_id']!r} appears twice")
        seen.add(str(row["mark_id"]))
    return rows


def import_marks(path: str | Path, lake: Lake) -> int:
    """Validate `path` and write it as one file of the marks table, then bring the drives'
    visits (derived tables) up to date; returns the mark count. The caller holds the lock."""
    rows = read_marks(path)
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(path).resolve().stem)
    existing = lake.read("marks").to_pylist()
    taken = {r["mark_id"]: r["source_file"] for r in existing
             if Path(r["source_file"]).resolve() != Path(path).resolve()}
    for row in rows:
        if row["mark_id"] in taken:
            raise MarksError(f"{path}: mark id {row['mark_id']!r} already imported from "
                             f"{taken[row['mark_id']]}")
    lake.write_batch("marks", pa.Table.from_pylist(rows), stem)
    refresh(lake, echo=lambda line: print(line, file=sys.stderr))
    return len(rows)
