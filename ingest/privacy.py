"""Home zones: the places (a participant's home, work) whose positions the lake never keeps.

Zones come from a GeoJSON file named in `[privacy] zones = "FILE"`, either in the lake's
`params.toml` (zones of every participant, or of the one a feature's `participant_id` names) or
in a participant's `profile.toml` (that participant's own). A feature is a Polygon or
MultiPolygon, or a Point with a `radius_m` property (a circle). At ingest a fix is private when
it lies in a zone or its line to the fix before or after crosses one: it is kept as a row
with no position (`flag = 'private'`, not usable), so no position, track line or interpolated
frame position falls in a zone. The zones themselves go to the `privacy_zones` table, where
the views keep visits away from the marks inside them. The video frames stay; their
positions go.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import geopandas as gpd
import numpy as np
import pyarrow as pa
import pyogrio
import shapely
from pyproj import Transformer

from drivelake.ingest.profile import Profile
from drivelake.maps.crs import WGS84, local_crs
from drivelake.warehouse import Lake
from drivelake.warehouse.params import LAKE_PARAMS_FILE
from drivelake.warehouse.schemas import PRIVACY_ZONES

CIRCLE_SEGMENTS: Final = 16  # per quarter circle: a circle becomes a 64-gon
PRIVATE_FLAG: Final = "private"


class ZoneError(ValueError):
    """A zone file or privacy section that cannot be used; the message names the file."""


@dataclass(frozen=True)
class Zones:
    """Zones as polygons in EPSG:4326, with the participant each belongs to (None: all)."""

    path: Path
    frame: gpd.GeoDataFrame  # participant_id, zone_id, geometry

    def fingerprint(self) -> str:
        return hashlib.sha256(self.path.read_bytes()).hexdigest()[:16]

    def of(self, participant_id: str) -> gpd.GeoDataFrame:
        pid = self.frame["participant_id"]
        return self.frame[pid.isna() | (pid == participant_id)]


def _circle(point: shapely.Point, radius_m: float) -> shapely.Polygon:
    """A circle of `radius_m` round a lon/lat point, drawn in the point's UTM zone."""
    crs = local_crs(np.array([point.x]), np.array([point.y]))
    there = Transformer.from_crs(WGS84, crs, always_xy=True)
    back = Transformer.from_crs(crs, WGS84, always_xy=True)
    disc = shapely.Point(*there.transform(point.x, point.y)).buffer(radius_m, CIRCLE_SEGMENTS)
    return shapely.transform(disc, lambda xy: np.column_stack(back.transform(xy[:, 0], xy[:, 1])))


def read_zones(path: str | Path, participant_id: str | None = None) -> Zones:
    """The zones of a GeoJSON file; ZoneError names the file and the feature at fault.
    `participant_id`: the file is that participant's (their profile's), whatever it says."""
    path = Path(path)
    if not path.is_file():
        raise ZoneError(f"{path}: zone file not found")
    try:
        frame = gpd.read_file(path)
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError, OSError,
            ValueError) as exc:
        raise ZoneError(f"{path}: not a readable GeoJSON zone file "
                        f"({str(exc).splitlines()[0][:120]})") from None
    if frame.empty:
        raise ZoneError(f"{path}: no zones (the file has no features)")
    frame = frame.to_crs(WGS84) if frame.crs is not None else frame.set_crs(WGS84)
    shapes, owners, names = [], [], []
    for n, row in enumerate(frame.itertuples(index=False), start=1):
        geometry, where = row.geometry, f"{path}: feature {n}"
        if geometry is None or geometry.is_empty:
            raise ZoneError(f"{where}: no geometry")
        if geometry.geom_type == "Point":
            radius = getattr(row, "radius_m", None)
            if not isinstance(radius, int | float) or not np.isfinite(radius) or radius <= 0:
                raise ZoneError(f"{where}: a Point zone needs a positive radius_m, got {radius!r}")
            geometry = _circle(geometry, float(radius))
        elif geometry.geom_type not in ("Polygon", "MultiPolygon"):
            raise ZoneError(f"{where}: {geometry.geom_type} is not a zone (Polygon, MultiPolygon "
                            "or Point with radius_m)")
        elif not geometry.is_valid:
            raise ZoneError(f"{where}: invalid polygon ({shapely.is_valid_reason(geometry)})")
        owner = participant_id or getattr(row, "participant_id", None)
        shapes.append(geometry)
        owners.append(owner if isinstance(owner, str) and owner else None)
        names.append(str(getattr(row, "zone_id", None) or f"{path.stem}#{n}"))
    return Zones(path, gpd.GeoDataFrame({"participant_id": owners, "zone_id": names},
                                        geometry=shapes, crs=WGS84))


def _zones_setting(config: Path) -> Path | None:
    """The zone file the lake config's `[privacy] zones` names (relative to that file)."""
    try:
        section = tomllib.loads(config.read_text()).get("privacy", {})
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ZoneError(f"{config}: cannot read its [privacy] section ({exc})") from None
    if not isinstance(section, dict) or set(section) - {"zones"}:
        raise ZoneError(f"{config}: [privacy] takes one key, zones = \"FILE.geojson\"")
    zones = section.get("zones")
    if zones is None:
        return None
    if not isinstance(zones, str) or not zones:
        raise ZoneError(f"{config}: [privacy] zones must be a file name, got {zones!r}")
    return (config.parent / zones).resolve()


def lake_zones(lake_root: Path) -> Zones | None:
    """The zones of the lake's config (`<lake>/params.toml` [privacy]), if it names any."""
    config = lake_root / LAKE_PARAMS_FILE
    found = _zones_setting(config) if config.is_file() else None
    return read_zones(found) if found else None


def profile_zones(profile: Profile, participant_id: str) -> Zones | None:
    """The zones a participant's profile names in its [privacy] section, if any."""
    return read_zones(profile.zones_file, participant_id) if profile.zones_file else None


def private_fixes(lat_deg: np.ndarray, lon_deg: np.ndarray,
                  zones: gpd.GeoDataFrame) -> np.ndarray:
    """Which fixes (in time order) are private: inside a zone, or joined by a straight line to
    a neighbour across one. Missing positions are left to the log's own flags."""
    lat, lon = np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float)
    private = np.zeros(lat.size, dtype=bool)
    known = np.flatnonzero(np.isfinite(lat) & np.isfinite(lon))
    if zones.empty or known.size == 0:
        return private
    area = shapely.union_all(zones.geometry.to_numpy())
    xy = np.column_stack([lon[known], lat[known]])
    private[known] = shapely.intersects(shapely.points(xy), area)
    if known.size > 1:
        lines = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        crossing = shapely.intersects(lines, area)
        private[known[:-1]] |= crossing
        private[known[1:]] |= crossing
    return private


def zones_table(zones: list[Zones]) -> pa.Table:
    """The privacy_zones rows: each polygon part's outer ring, vertex by vertex."""
    rows = []
    for found in zones:
        for row in found.frame.itertuples(index=False):
            parts = getattr(row.geometry, "geoms", [row.geometry])
            for k, part in enumerate(parts):
                zone_id = row.zone_id if len(parts) == 1 else f"{row.zone_id}.{k + 1}"
                rows += [{"participant_id": row.participant_id, "zone_id": zone_id,
                          "vertex_no": v, "lat_deg": lat, "lon_deg": lon,
                          "source_file": str(found.path)}
                         for v, (lon, lat) in enumerate(part.exterior.coords)]
    return pa.Table.from_pylist(rows, schema=PRIVACY_ZONES.schema)


def write_zones(lake: Lake, zones: list[Zones], participants: set[str]) -> bool:
    """Replace the lake-wide zones and those of `participants` (the ones this ingest read the
    profiles of) in the privacy_zones table, keeping other participants' zones; True if it
    changed. The caller holds the lake's lock."""
    old = lake.read("privacy_zones")
    kept = [r for r in old.to_pylist()
            if r["participant_id"] is not None and r["participant_id"] not in participants]
    table = pa.concat_tables([pa.Table.from_pylist(kept, schema=PRIVACY_ZONES.schema),
                              zones_table(zones)])
    order = [("zone_id", "ascending"), ("vertex_no", "ascending")]
    if old.sort_by(order).to_pylist() == table.sort_by(order).to_pylist():
        return False
    lake.write_batch("privacy_zones", table, "privacy_zones")
    return True
