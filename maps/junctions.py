"""Road junctions of an OSM network: nodes where at least three arms meet, merged into one
junction per place (a dual carriageway's two crossings, a roundabout's entries), with the arm
count and a geometry class.

An arm is a way leaving a node: a way through the node gives two, a way ending there one. A node
with three or more arms is a junction node. Junction nodes closer than `merge_m` that one way
joins within LINK_FACTOR * merge_m along it, or on the same roundabout, are one junction (an
overpass above a junction is not part of it). Its arms are the ways that leave the group
(followed until they reach another member, which makes them internal, or until they are
`merge_m` away), and arms pointing the same way within `same_arm_deg` (the two one-way
halves of a dual carriageway) count once. Classes: roundabout; 4-way; T (three arms, two of
them opposite within 30 deg); Y (three arms otherwise); other.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Final

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely import STRtree, points

from drivelake.maps.osm import Roads

MERGE_M: Final = 25.0
SLIP_LANE_M: Final = 60.0
LINK_FACTOR: Final = 2.0  # merged nodes are joined along one way within this many merge_m
SAME_ARM_DEG: Final = 30.0
OPPOSITE_TOLERANCE_DEG: Final = 30.0


@dataclass
class Junction:
    node_ids: list[int]
    x_m: float
    y_m: float
    arms: int
    geometry_class: str
    way_ids: list[int] = field(default_factory=list)
    road_classes: list[str] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    slip_lane_ids: list[int] = field(default_factory=list)  # nodes of slip lanes folded in


def _arms_by_node(roads: Roads) -> dict[int, list[tuple[int, int, int]]]:
    """Node -> its arms as (way index, position in the way, step +1/-1), for nodes on two or
    more ways or met twice by one (a loop)."""
    count: dict[int, int] = defaultdict(int)
    for way in roads.ways:
        for node in set(way.node_ids):
            count[node] += 1
    arms: dict[int, list[tuple[int, int, int]]] = defaultdict(list)
    for w, way in enumerate(roads.ways):
        refs = way.node_ids
        closed = len(refs) > 2 and refs[0] == refs[-1]
        last = len(refs) - 1
        for i, node in enumerate(refs[:-1] if closed else refs):
            if count[node] < 2 and not closed:
                continue
            if i > 0 or closed:
                arms[node].append((w, i if i > 0 else last, -1))
            if i < last:
                arms[node].append((w, i, +1))
    return {n: a for n, a in arms.items() if len(a) >= 3}


def _walk(roads: Roads, xy: dict[int, tuple[float, float]], arm: tuple[int, int, int],
          members: set[int], reach_m: float) -> tuple[int, float, float] | None:
    """Follow an arm along its way: None where it reaches another member (internal), else
    the node where it is `reach_m` along (or the way's end) and that node's position."""
    w, i, step = arm
    refs = roads.ways[w].node_ids
    x0, y0 = xy[refs[i]]
    walked, j = 0.0, i
    while 0 <= j + step < len(refs):
        j += step
        node = refs[j]
        if node in members:
            return None
        x, y = xy[node]
        walked += math.hypot(x - x0, y - y0)
        x0, y0 = x, y
        if walked >= reach_m:
            break
    return refs[j], x0, y0


def _bearing_groups(bearings: list[float], tolerance_deg: float) -> list[float]:
    """Bearings (deg) with those within `tolerance_deg` of a kept one dropped."""
    kept: list[float] = []
    for b in sorted(bearings):
        if all(abs((b - k + 180) % 360 - 180) > tolerance_deg for k in kept):
            kept.append(b)
    return kept


def _geometry_class(bearings: list[float], roundabout: bool) -> str:
    if roundabout:
        return "roundabout"
    if len(bearings) == 4:
        return "4-way"
    if len(bearings) == 3:
        opposite = any(abs(abs((a - b + 180) % 360 - 180) - 180) <= OPPOSITE_TOLERANCE_DEG
                       for k, a in enumerate(bearings) for b in bearings[k + 1:])
        return "T" if opposite else "Y"
    return "other"


def _linked(roads: Roads, xy: dict[int, tuple[float, float]], a_nodes: list[int],
            b_nodes: list[int], reach_m: float) -> np.ndarray:
    """For each pair of nodes: do they lie on one way within `reach_m` of each other along
    it? Junction nodes near each other but not joined by a road (an overpass above a junction,
    two streets that come close) are not one junction."""
    wanted = set(a_nodes) | set(b_nodes)
    places: dict[int, list[tuple[int, float]]] = defaultdict(list)  # node -> (way, station)
    for w, way in enumerate(roads.ways):
        if wanted.isdisjoint(way.node_ids):
            continue
        pts = np.array([xy[n] for n in way.node_ids])
        station = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        for node, s_m in zip(way.node_ids, station.tolist(), strict=True):
            if node in wanted:
                places[node].append((w, s_m))
    out = np.zeros(len(a_nodes), dtype=bool)
    for k, (a, b) in enumerate(zip(a_nodes, b_nodes, strict=True)):
        out[k] = a == b or any(wa == wb and abs(sa - sb) <= reach_m
                               for wa, sa in places[a] for wb, sb in places[b])
    return out


def find_junctions(roads: Roads, xy: dict[int, tuple[float, float]],
                   keep: set[int] | None = None, merge_m: float = MERGE_M) -> list[Junction]:
    """The network's junctions (only those with a node in `keep`, where given: a roundabout
    the drive passed keeps its far entries); `xy`: every road node's position in a metric
    CRS."""
    arms = _arms_by_node(roads)
    nodes = list(arms)
    if not nodes:
        return []
    coords = np.array([xy[n] for n in nodes])
    tree = STRtree(points(coords))
    left, right = tree.query(points(coords), predicate="dwithin", distance=merge_m)
    linked = _linked(roads, xy, [nodes[k] for k in left], [nodes[k] for k in right],
                     LINK_FACTOR * merge_m)
    left, right = left[linked], right[linked]
    index = {n: k for k, n in enumerate(nodes)}
    ring_pairs = []
    for way in roads.ways:
        if way.roundabout:
            on_ring = [index[n] for n in way.node_ids if n in index]
            ring_pairs += [(on_ring[0], k) for k in on_ring[1:]]
    if ring_pairs:
        extra = np.array(ring_pairs).T
        left, right = np.concatenate([left, extra[0]]), np.concatenate([right, extra[1]])
    graph = coo_matrix((np.ones(left.size), (left, right)), shape=(len(nodes), len(nodes)))
    _, label = connected_components(graph, directed=False)
    out = []
    order = np.argsort(label, kind="stable")
    for group in np.split(order, np.flatnonzero(np.diff(label[order])) + 1):
        members = [nodes[k] for k in group]
        if keep is not None and keep.isdisjoint(members):
            continue
        cx, cy = coords[group].mean(axis=0)
        member_set = set(members)
        roundabout = any(roads.ways[a[0]].roundabout for n in members for a in arms[n])
        bearings = []
        ways = set()
        for node in members:
            for arm in arms[node]:
                ways.add(arm[0])
                if roads.ways[arm[0]].roundabout:
                    continue
                reached = _walk(roads, xy, arm, member_set, merge_m)
                if reached is not None:
                    bearings.append(math.degrees(math.atan2(reached[1] - cx, reached[2] - cy))
                                    % 360)
        kept = _bearing_groups(bearings, SAME_ARM_DEG)
        out.append(Junction(sorted(members), float(cx), float(cy), len(kept),
                            _geometry_class(kept, roundabout),
                            sorted(roads.ways[w].way_id for w in ways),
                            sorted({roads.ways[w].highway for w in ways}),
                            sorted({roads.ways[w].name for w in ways if roads.ways[w].name})))
    return out


def merge_slip_lanes(junctions: list[Junction], roads: Roads,
                     reach_m: float = SLIP_LANE_M) -> list[Junction]:
    """Fold slip lanes into the junction they bypass. A slip lane (a `*_link` way) meets its
    roads in small junctions a few tens of metres from the main one; each junction with a link
    arm that lies within `reach_m` of a junction with at least as many arms, on one of the same
    roads, joins the nearest such one (its nodes in `slip_lane_ids`; the main junction keeps
    its centre, arms and class)."""
    highway = {w.way_id: w.highway for w in roads.ways}
    is_link = {way_id: cls.endswith("_link") for way_id, cls in highway.items()}
    xy = np.array([(j.x_m, j.y_m) for j in junctions]).reshape(-1, 2)
    gone: set[int] = set()
    order = sorted(range(len(junctions)), key=lambda k: junctions[k].arms)
    for k in order:
        small = junctions[k]
        roads_of = {w for w in small.way_ids if not is_link[w]}
        if not any(is_link[w] for w in small.way_ids) or not roads_of:
            continue
        dist_m = np.hypot(*(xy - xy[k]).T)
        hosts = [h for h in np.argsort(dist_m).tolist()
                 if h != k and h not in gone and dist_m[h] <= reach_m
                 and junctions[h].arms >= small.arms and roads_of & set(junctions[h].way_ids)]
        if not hosts:
            continue
        host = junctions[hosts[0]]
        host.slip_lane_ids = sorted(set(host.slip_lane_ids) | set(small.node_ids)
                                    | set(small.slip_lane_ids))
        host.way_ids = sorted(set(host.way_ids) | set(small.way_ids))
        host.road_classes = sorted(set(host.road_classes) | set(small.road_classes))
        gone.add(k)
    return [j for k, j in enumerate(junctions) if k not in gone]
