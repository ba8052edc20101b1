"""`mark propose` against the simulator's world exported as OpenStreetMap: every intersection
the drives pass is proposed once, and the proposals carry the map's control tags, which at
a share of intersections differ from the truth (as the paper found of OSM)."""

from __future__ import annotations

import polars as pl
import pytest

from drivelake.evaluation.proposals import agreement, map_study
from drivelake.maps.osm import read_roads
from drivelake.maps.propose import propose_marks
from drivelake.sim.presets import PRESETS


@pytest.mark.parametrize(("preset", "seed"), [("default", 5), ("hard", 77)])
def test_proposals_match_the_simulated_intersections(tmp_path, preset, seed):
    tracks, truth, osm = map_study(tmp_path, preset, seed)  # 18 drives of 200 s, no video
    found = agreement(propose_marks(osm, tracks), truth)
    assert found.n_true > 100
    assert found.recall >= 0.98, found.missed
    assert found.duplicates == 0
    assert found.tags_as_mapped >= 0.97  # the proposals say what the map says...
    assert found.map_wrong == pytest.approx(PRESETS[preset].map_wrong_share, abs=0.08)
    assert found.wrong_kept >= 0.95  # ...wrong tags included: evidence, not truth
    assert found.class_agrees >= 0.97


def test_simulate_writes_the_study_map(cohort):
    roads = read_roads(cohort / "map.osm")
    assert {w.highway for w in roads.ways} == {"tertiary", "residential"}
    drives = pl.read_parquet(cohort / "truth" / "drives.parquet")["drive_id"].to_list()
    assert sorted(w.name for w in roads.ways if w.highway == "tertiary") == sorted(
        f"{d} road" for d in drives)
