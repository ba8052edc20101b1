"""How well proposed marks (`mark propose`) match the true intersections of a simulated study.

A true intersection is found where a proposal lies within `match_m` of its node; a duplicate
is a true intersection that is the nearest one of two proposals within reach. The control and
geometry class are compared at the nearest proposal of each found intersection.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import geopandas as gpd
import numpy as np
from pyproj import Transformer

from drivelake.maps.crs import WGS84, local_crs

MATCH_M: Final = 10.0
CLASS_OF_KIND: Final = {"4way": "4-way", "T": "T", "Y": "Y"}


@dataclass(frozen=True)
class ProposalAgreement:
    n_true: int
    n_proposals: int
    recall: float
    duplicates: int
    unmatched_proposals: int  # not the nearest proposal of any true intersection within reach
    tags_as_mapped: float  # proposals whose osm_control is what the map says
    map_wrong: float  # true intersections the map tags wrongly
    wrong_kept: float  # of those, proposals that report the map's (wrong) tag, not the truth
    class_agrees: float
    missed: tuple[str, ...]


def agreement(proposals: gpd.GeoDataFrame, truth: list[dict[str, object]],
              match_m: float = MATCH_M) -> ProposalAgreement:
    """Truth rows: sim.drive.passed_marks (mark_id, lat, lon, kind, control, map_control)."""
    lon = np.array([m["lon"] for m in truth], dtype=float)
    lat = np.array([m["lat"] for m in truth], dtype=float)
    to_local = Transformer.from_crs(WGS84, local_crs(lon, lat), always_xy=True)
    px, py = to_local.transform(proposals.geometry.x.to_numpy(), proposals.geometry.y.to_numpy())
    tx, ty = to_local.transform(lon, lat)
    dist_m = np.hypot(np.subtract.outer(tx, px), np.subtract.outer(ty, py))
    found = dist_m.min(axis=1) <= match_m
    nearest_truth = dist_m.argmin(axis=0)[dist_m.min(axis=0) <= match_m].tolist()
    pick = dist_m.argmin(axis=1)[found]
    said = proposals["osm_control"].to_numpy()[pick]
    classes = proposals["geometry_class"].to_numpy()[pick]
    mapped = np.array([m["map_control"] for m in truth])
    control = np.array([m["control"] for m in truth])
    wrong = (mapped != control)[found]
    expected = np.array([CLASS_OF_KIND[str(m["kind"])] for m in truth])[found]
    return ProposalAgreement(
        len(truth), len(proposals), float(found.mean()),
        len(nearest_truth) - len(set(nearest_truth)), len(proposals) - len(set(nearest_truth)),
        float((said == mapped[found]).mean()), float((mapped != control).mean()),
        float((said[wrong] != control[found][wrong]).mean()) if wrong.any() else float("nan"),
        float((classes == expected).mean()),
        tuple(str(truth[i]["mark_id"]) for i in np.flatnonzero(~found)))
