"""The drivable road network of an OSM extract (.osm.pbf, .osm, .osm.bz2) read with pyosmium.

Kept: ways tagged with a drivable `highway` class (service roads, tracks, paths and ways under
construction are not intersections a study marks), their node ids and positions, and the nodes
that carry traffic-control tags (`highway=traffic_signals|stop|give_way`, `crossing=*`,
`stop=*`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import osmium

DRIVABLE: Final = frozenset({
    "motorway", "trunk", "primary", "secondary", "tertiary", "unclassified", "residential",
    "living_street", "road", "motorway_link", "trunk_link", "primary_link", "secondary_link",
    "tertiary_link"})
CONTROL_HIGHWAY: Final = frozenset({"traffic_signals", "stop", "give_way"})


class OsmError(ValueError):
    """An OSM file that cannot be used; the message names the file."""


@dataclass
class Way:
    way_id: int
    highway: str
    name: str | None
    roundabout: bool
    node_ids: list[int]


@dataclass
class Roads:
    """The extract's drivable ways, every position of their nodes, and the control nodes."""

    path: Path
    ways: list[Way]
    node_lon_lat: dict[int, tuple[float, float]]
    controls: list[tuple[int, float, float, tuple[str, ...]]]  # node id, lon, lat, tags

    def bounds(self) -> tuple[float, float, float, float]:
        """(min lon, min lat, max lon, max lat) of the road nodes."""
        xy = np.array(list(self.node_lon_lat.values()))
        return (float(xy[:, 0].min()), float(xy[:, 1].min()), float(xy[:, 0].max()),
                float(xy[:, 1].max()))


def _control_tags(tags: osmium.osm.TagList) -> tuple[str, ...]:
    found = []
    if tags.get("highway") in CONTROL_HIGHWAY:
        found.append(tags["highway"])
    for key in ("crossing", "stop"):
        if key in tags:
            found.append(f"{key}={tags[key]}")
    return tuple(found)


def read_roads(path: str | Path) -> Roads:
    """The drivable roads of `path`; OsmError where the file is missing, unreadable or holds no
    drivable road."""
    path = Path(path)
    if not path.is_file():
        raise OsmError(f"{path}: file not found")
    ways, positions, controls = [], {}, []
    try:
        processor = (osmium.FileProcessor(str(path)).with_locations()
                     .with_filter(osmium.filter.KeyFilter("highway", "crossing", "stop")))
        for obj in processor:
            if obj.is_node():
                tags = _control_tags(obj.tags)
                if tags and obj.location.valid():
                    controls.append((obj.id, obj.location.lon, obj.location.lat, tags))
            elif obj.is_way() and obj.tags.get("highway") in DRIVABLE:
                refs = [n.ref for n in obj.nodes]
                for n in obj.nodes:
                    if n.location.valid():
                        positions[n.ref] = (n.location.lon, n.location.lat)
                ways.append(Way(obj.id, obj.tags["highway"], obj.tags.get("name"),
                                obj.tags.get("junction") in ("roundabout", "circular"), refs))
    except RuntimeError as exc:  # libosmium: a truncated or foreign file
        raise OsmError(f"{path}: not a readable OSM file ({str(exc).splitlines()[0]})") from None
    if not ways:
        raise OsmError(f"{path}: no drivable roads (ways tagged highway="
                       f"{'|'.join(sorted(DRIVABLE))[:60]}...)")
    return Roads(path, ways, positions, controls)
