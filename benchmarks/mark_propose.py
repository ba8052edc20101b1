"""`mark propose` on the Kings County extract, against reading the file alone; and its recall on
simulated studies whose world the simulator exported as OpenStreetMap.

    python -m benchmarks.mark_propose [--repeat 3] [--sim-participants 30]

Printed in the same run: one bare pyosmium pass over every object of the extract (the
baseline: reading the file alone), read_roads (drivable ways and control nodes, filtered in
C++, with locations) and propose_marks along the extract's 6 Android phone trips, each the best
of `--repeat`, with their ratio to the baseline. Then, per preset, on 3 drives of 1500 s whose
worlds lie apart and on `--sim-participants` x 4 drives of 300 s (no video): true
intersections passed, proposals, recall (a proposal within 10 m), duplicates, the map's tags
agreeing with the proposal, and the share of the map's tags that are wrong against the truth.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

import osmium
import polars as pl

from drivelake.evaluation.proposals import agreement, map_study
from drivelake.maps.osm import read_roads
from drivelake.maps.propose import propose_marks

KINGS = Path(__file__).resolve().parents[2] / "shared/realdata/pyosmroute-kings-county/example-data"


def _best_s(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def _kings_tracks() -> pl.DataFrame:
    frames = []
    for n, trip in enumerate(sorted((KINGS / "test").glob("* - Normal Drive_Android.csv"))):
        fixes = pl.read_csv(trip, skip_rows=1)
        frames.append(fixes.select(pl.lit("R").alias("participant_id"),
                                   pl.lit(f"trip{n}").alias("drive_id"),
                                   pl.col("Longitude").alias("lon_deg"),
                                   pl.col("Latitude").alias("lat_deg")))
    return pl.concat(frames)


def kings(repeat: int) -> None:
    pbf = KINGS / "osm_ns/kings_cty.pbf"
    tracks = _kings_tracks()

    def bare_pass() -> int:
        return sum(1 for _ in osmium.FileProcessor(str(pbf)))

    read_s = _best_s(bare_pass, repeat)
    roads_s = _best_s(lambda: read_roads(pbf), repeat)
    propose_s = _best_s(lambda: propose_marks(pbf, tracks), repeat)
    marks = propose_marks(pbf, tracks)
    print(f"Kings County ({pbf.stat().st_size / 1e6:.1f} MB, {tracks['drive_id'].n_unique()} "
          f"trips, {tracks.height} fixes): bare osmium pass {read_s:.2f} s; read_roads "
          f"{roads_s:.2f} s ({roads_s / read_s:.2f}x); propose_marks {propose_s:.2f} s "
          f"({propose_s / read_s:.2f}x the bare pass) -> {len(marks)} proposals")


def simulated(participants: int) -> None:
    """Two layouts per preset: one long drive in each of the 3 regions (worlds apart, as on a
    real map), and `participants` x 4 drives, whose separately drawn roads cross one another's
    without shared nodes (the simulator's artefact: extra proposals and a few duplicates)."""
    for (preset, seed), (people, drives, duration_s) in itertools.product(
            (("default", 101), ("hard", 202)), ((3, 1, 1500.0), (participants, 4, 300.0))):
        with tempfile.TemporaryDirectory() as tmp:
            tracks, truth, osm = map_study(Path(tmp), preset, seed, people, drives, duration_s)
            t0 = time.perf_counter()
            proposals = propose_marks(osm, tracks)
            took_s = time.perf_counter() - t0
        found = agreement(proposals, truth)
        print(f"{preset}, {people} x {drives} drives of {duration_s:g} s: {found.n_true} true "
              f"intersections passed, {found.n_proposals} proposals in {took_s:.2f} s; "
              f"recall {found.recall:.1%} (missed "
              f"{len(found.missed)}); duplicates {found.duplicates}; proposals at no passed "
              f"intersection {found.unmatched_proposals}; tags as mapped "
              f"{found.tags_as_mapped:.1%}; map tags wrong vs truth {found.map_wrong:.1%}, "
              f"reported as mapped {found.wrong_kept:.1%}; class agrees {found.class_agrees:.1%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sim-participants", type=int, default=30)
    args = parser.parse_args()
    kings(args.repeat)
    simulated(args.sim_participants)


if __name__ == "__main__":
    main()
