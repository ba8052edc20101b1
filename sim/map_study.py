"""A simulated study for the map work, without video: each drive's GPS log (cleaned as ingest
cleans it), the intersections it passed (truth) and the study's OpenStreetMap file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from drivelake.ingest.drivelog import read_drive_log
from drivelake.sim.cohort import drive_specs, write_map
from drivelake.sim.drive import passed_marks, planned_drive, write_drive_log
from drivelake.sim.presets import PRESETS
from drivelake.sim.world import drive_route, gps_fixes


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
