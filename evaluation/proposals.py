"""How well proposed marks (`mark propose`) match the true intersections of a simulated study,
and that study itself: each drive's GPS log (cleaned as ingest cleans it), the intersections it
passed (truth) and the study's OpenStreetMap file, made without rendering video.

A true intersection is found where a proposal lies within `match_m` of its node; a duplicate
is a true intersection that is the nearest one of two proposals within reach. The control and
geometry class are compared at the nearest proposal of each found intersection.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final

import geopandas as gpd
import numpy as np
import polars as pl
from pyproj import Transformer

from drivelake.ingest.drivelog import read_drive_log
from drivelake.maps.crs import WGS84, local_crs
from drivelake.sim.cohort import drive_specs, write_map
from drivelake.sim.drive import passed_marks, planned_drive, write_drive_log
from drivelake.sim.presets import PRESETS
from drivelake.sim.world import drive_route, gps_fixes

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


def map_study(folder: Path, preset: str, seed: int, participants: int = 6, drives: int = 3,
              duration_s: float = 200.0) -> tuple[pl.DataFrame, list[dict[str, object]], Path]:
    """(usable fixes as participant_id, drive_id, lon_deg, lat_deg; truth marks; map.osm)."""
    specs = drive_specs(participants, drives, np.random.default_rng(seed), (640, 360), 10.0,
                        duration_s, None, preset, seed, {}, 3.0)
    tracks, truth = [], []
    for spec in specs:
        plan, rng = planned_drive(spec)
        motion = drive_route(rng, plan, spec.duration_s, spec.fps)
        fixes = gps_fixes(rng, motion, spec.route, spec.start_utc,
                          noise_m=PRESETS[preset].gps_noise_m,
                          outlier_share=PRESETS[preset].gps_outlier_share)
        log = read_drive_log(write_drive_log(folder / f"{spec.drive_id}.csv", fixes))
        tracks += [{"participant_id": spec.participant_id, "drive_id": spec.drive_id,
                    "lon_deg": w.lon_deg, "lat_deg": w.lat_deg}
                   for w in log.waypoints if w.usable]
        truth += passed_marks(motion, spec.route, {"drive_id": spec.drive_id})
    return pl.DataFrame(tracks), truth, write_map(specs, folder / "map.osm")
