"""`mark propose` against the simulator's world exported as OpenStreetMap: every intersection
the drives pass is proposed once, and the proposals carry the map's control tags, which at
a share of intersections differ from the truth (as the paper found of OSM)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest
from pyproj import Transformer

from drivelake.ingest.drivelog import read_drive_log
from drivelake.maps.crs import WGS84, local_crs
from drivelake.maps.osm import read_roads
from drivelake.maps.propose import propose_marks
from drivelake.sim.cohort import drive_specs, write_map
from drivelake.sim.drive import passed_marks, planned_drive, write_drive_log
from drivelake.sim.presets import PRESETS
from drivelake.sim.world import drive_route, gps_fixes

MATCH_M = 10.0


def _study(tmp_path: Path, preset: str, seed: int) -> tuple[pl.DataFrame, list[dict], Path]:
    """18 drives of 200 s (no video): their cleaned GPS tracks, truth marks and the map."""
    specs = drive_specs(6, 3, np.random.default_rng(seed), (640, 360), 10.0, 200.0, None,
                        preset, seed, {}, 3.0)
    tracks, truth = [], []
    for spec in specs:
        plan, rng = planned_drive(spec)
        motion = drive_route(rng, plan, spec.duration_s, spec.fps)
        fixes = gps_fixes(rng, motion, spec.route, spec.start_utc,
                          noise_m=PRESETS[preset].gps_noise_m,
                          outlier_share=PRESETS[preset].gps_outlier_share)
        log = read_drive_log(write_drive_log(tmp_path / f"{spec.drive_id}.csv", fixes))
        tracks += [{"participant_id": spec.participant_id, "drive_id": spec.drive_id,
                    "lon_deg": w.lon_deg, "lat_deg": w.lat_deg}
                   for w in log.waypoints if w.usable]
        truth += passed_marks(motion, spec.route, {"drive_id": spec.drive_id})
    return pl.DataFrame(tracks), truth, write_map(specs, tmp_path / "map.osm")


@pytest.mark.parametrize(("preset", "seed"), [("default", 5), ("hard", 77)])
def test_proposals_match_the_simulated_intersections(tmp_path, preset, seed):
    tracks, truth, osm = _study(tmp_path, preset, seed)
    proposals = propose_marks(osm, tracks)
    crs = local_crs(tracks["lon_deg"].to_numpy(), tracks["lat_deg"].to_numpy())
    to_local = Transformer.from_crs(WGS84, crs, always_xy=True)
    px, py = to_local.transform(proposals.geometry.x.to_numpy(), proposals.geometry.y.to_numpy())
    tx, ty = to_local.transform([m["lon"] for m in truth], [m["lat"] for m in truth])
    dist_m = np.hypot(np.subtract.outer(tx, px), np.subtract.outer(ty, py))
    found = dist_m.min(axis=1) <= MATCH_M
    assert len(truth) > 100
    assert found.mean() >= 0.98, [truth[i]["mark_id"] for i in np.flatnonzero(~found)]
    # no duplicate: no true intersection is the nearest one of two proposals within reach
    nearest_truth = dist_m.argmin(axis=0)[dist_m.min(axis=0) <= MATCH_M]
    assert len(nearest_truth) == len(set(nearest_truth.tolist()))
    # the proposals say what the map says, wrong tags included
    pick = dist_m.argmin(axis=1)
    said = np.array([proposals.osm_control[pick[i]] for i in range(len(truth))])[found]
    mapped = np.array([m["map_control"] for m in truth])[found]
    true = np.array([m["control"] for m in truth])[found]
    assert (said == mapped).mean() >= 0.97
    wrong = mapped != true
    assert wrong.mean() == pytest.approx(PRESETS[preset].map_wrong_share, abs=0.08)
    assert (said[wrong] != true[wrong]).mean() >= 0.95
    kinds = {"4way": "4-way", "T": "T", "Y": "Y"}
    classes = np.array([proposals.geometry_class[pick[i]] for i in range(len(truth))])[found]
    expected = np.array([kinds[m["kind"]] for m in truth])[found]
    assert (classes == expected).mean() >= 0.97


def test_simulate_writes_the_study_map(cohort):
    roads = read_roads(cohort / "map.osm")
    assert {w.highway for w in roads.ways} == {"tertiary", "residential"}
    drives = pl.read_parquet(cohort / "truth" / "drives.parquet")["drive_id"].to_list()
    assert sorted(w.name for w in roads.ways if w.highway == "tertiary") == sorted(
        f"{d} road" for d in drives)
