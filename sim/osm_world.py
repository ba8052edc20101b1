"""The simulated world as an OpenStreetMap file, the map a simulated study proposes marks from.

Each drive's route becomes one way along its street's centre line (EGO_LATERAL_M left of the
ego's lane) that passes through every intersection's node; each other arm of an intersection is
a side street of ARM_M ending at that node, so a 4-way has four arms, a T three and a Y three.
Controls are tagged the way the map says they are (`Intersection.map_control`, which at the
preset's `map_wrong_share` of intersections differs from the truth): `highway=traffic_signals`
on the node, `highway=stop` on the approach at the stop line. Written with pyosmium.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np
import osmium

from drivelake.sim.network import EGO_LATERAL_M
from drivelake.sim.path import Path as RoutePath
from drivelake.sim.world import Intersection, Route

SAMPLE_M: Final = 10.0  # route centre line sampled this often between intersections
ARM_M: Final = 80.0  # length of a side street
SAME_ARM_DEG: Final = 20.0  # a side arm this near the route's own direction is the route
BEFORE_LINE_M: Final = 1.0  # the route's samples stop this far before the stop line or turn
AFTER_TURN_M: Final = 3.0  # and resume this far past the turn's end


@dataclass
class OsmWorld:
    """Nodes (id, lon, lat, tags) and ways (id, node ids, tags) of one or more drives' worlds."""

    nodes: list[tuple[int, float, float, dict[str, str]]] = field(default_factory=list)
    ways: list[tuple[int, list[int], dict[str, str]]] = field(default_factory=list)
    _ids: Iterator[int] = field(default_factory=lambda: itertools.count(1))

    def node(self, route: Route, x_m: float, y_m: float, tags: dict[str, str] | None = None) -> int:
        lat, lon = route.lat_lon(x_m, y_m)
        node_id = next(self._ids)
        self.nodes.append((node_id, float(lon), float(lat), tags or {}))
        return node_id

    def way(self, node_ids: list[int], tags: dict[str, str]) -> None:
        self.ways.append((next(self._ids), node_ids, tags))


def _centre_xy(path: RoutePath, station_m: float) -> tuple[float, float]:
    """The street centre line beside the ego's lane at `station_m`."""
    x, y, h = path.pose(station_m)
    return (float(x[0] - EGO_LATERAL_M * math.sin(h[0])),
            float(y[0] + EGO_LATERAL_M * math.cos(h[0])))


def _window_m(x: Intersection) -> tuple[float, float]:
    """Approach stations where the route's centre line is the intersection's own (the turn)."""
    start = min(x.stop_line_m, x.turn_start_m if x.turn_start_m is not None else x.centre_m)
    end = x.turn_end_m + AFTER_TURN_M if x.turn_end_m is not None else x.centre_m
    return start - BEFORE_LINE_M, end


def _angle_deg(a_rad: float, b_rad: float) -> float:
    return abs(math.degrees((a_rad - b_rad + math.pi) % (2 * math.pi) - math.pi))


def _side_arms(x: Intersection) -> list[float]:
    """Arms the route itself does not run along: not back down the approach, nor the exit."""
    back = x.approach.heading0_rad + math.pi
    out = x.approach.heading0_rad + math.radians(x.turn_deg)
    return [a for a in x.arms_rad
            if min(_angle_deg(a, back), _angle_deg(a, out)) > SAME_ARM_DEG]


def add_drive(world: OsmWorld, path: RoutePath, intersections: Iterable[Intersection],
              route: Route, name: str) -> None:
    """One drive's route and the side streets of its intersections."""
    crossings = sorted(intersections, key=lambda x: x.centre_m)
    windows = [_window_m(x) for x in crossings]
    route_nodes: list[int] = []
    stations = np.append(np.arange(0.0, path.length_m, SAMPLE_M), path.length_m)
    k = 0
    for s in stations:
        while k < len(crossings) and s > windows[k][0]:
            x = crossings[k]
            if x.map_control == "stop_sign":
                route_nodes.append(world.node(route, *_centre_xy(path, x.stop_line_m),
                                              {"highway": "stop"}))
            tags = {"highway": "traffic_signals"} if x.map_control == "traffic_light" else {}
            node = world.node(route, *x.node_xy, tags)
            route_nodes.append(node)
            nx, ny = x.node_xy
            for n, arm in enumerate(_side_arms(x)):
                end = world.node(route, nx + ARM_M * math.cos(arm), ny + ARM_M * math.sin(arm))
                world.way([node, end], {"highway": "residential",
                                        "name": f"{x.mark_id} side {n + 1}"})
            k += 1
        if not any(a < s < b for a, b in windows):
            route_nodes.append(world.node(route, *_centre_xy(path, float(s))))
    world.way(route_nodes, {"highway": "tertiary", "name": f"{name} road"})


def write_osm(world: OsmWorld, out: str | Path) -> Path:
    """The world as an .osm (XML) or .osm.pbf file, by the suffix."""
    out = Path(out)
    writer = osmium.SimpleWriter(str(out), overwrite=True)
    try:
        for node_id, lon, lat, tags in world.nodes:
            writer.add_node(osmium.osm.mutable.Node(id=node_id, location=(lon, lat), tags=tags,
                                                    version=1))
        for way_id, refs, tags in world.ways:
            writer.add_way(osmium.osm.mutable.Way(id=way_id, nodes=refs, tags=tags, version=1))
    finally:
        writer.close()
    return out
