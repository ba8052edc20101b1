"""Simulate a cohort: participants x drives, with the truth tables beside the raw data."""

from __future__ import annotations

import csv
import datetime as dt
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Final

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from pyproj import Geod

from drivelake.sim.cabin import MOUNTS, draw_driver
from drivelake.sim.drive import DriveSpec, planned_drive, profile_toml, write_drive
from drivelake.sim.osm_world import OsmWorld, add_drive, write_osm
from drivelake.sim.overlay import CAMERA_STYLES
from drivelake.sim.presets import PRESETS
from drivelake.sim.vehicle import draw_vehicle
from drivelake.sim.world import Route, ScanHabit

# Home regions by participant, and each participant's camera make (sim.overlay), in turn, so
# the cohort spans real-world variety.
REGIONS: Final = (("America/New_York", (42.3601, -71.0589)),
                  ("America/Los_Angeles", (37.7749, -122.4194)),
                  ("Europe/London", (51.5072, -0.1276)))
CAMERAS: Final = tuple(CAMERA_STYLES.values())
CABIN_MOUNTS: Final = tuple(MOUNTS)
MARK_ERROR_M: Final = 3.0
GEOD: Final = Geod(ellps="WGS84")
MAP_NAME: Final = "map.osm"  # the simulated world as OpenStreetMap (sim.osm_world)
# Study groups a simulated cohort may be split into: drivers with left visual-field loss who
# compensate (more scans, wider, the first one more often to the blind side), and controls.
GROUP_HABITS: Final = {
    "control": (ScanHabit(), "none"),
    "vfl": (ScanHabit((2, 4), (0.3, 0.45, 0.25), 0.75), "left"),
}


def participant_groups(participants: int, groups: tuple[str, ...]) -> dict[str, str]:
    """Participant id -> group, the groups taken in turn (P01 the first, P02 the second...)."""
    return {f"P{p + 1:02d}": groups[p % len(groups)] for p in range(participants)} if groups else {}


def drive_specs(participants: int, drives: int, rng: np.random.Generator, size: tuple[int, int],
           fps: float, duration_s: float, segment_s: float | None,
           preset: str, seed: int, groups: dict[str, str],
           days_between_drives: float) -> list[DriveSpec]:
    """Every drive of the cohort, drawn from `rng` in order: who, when, where, which camera."""
    chosen = PRESETS[preset]
    specs = []
    for p in range(participants):
        style = CAMERAS[p % len(CAMERAS)]
        zone, (lat0, lon0) = REGIONS[p % len(REGIONS)]
        pid = f"P{p + 1:02d}"
        vehicle = draw_vehicle(np.random.default_rng([seed, 11, p]), chosen)  # its own stream
        # P01-P03 keep the windscreen camera of earlier cohorts; later ones take mounts in turn
        vehicle = replace(vehicle, cabin_mount=CABIN_MOUNTS[p % len(CABIN_MOUNTS)] if p >= 3
                          else "windscreen")
        driver = draw_driver(np.random.default_rng([seed, 14, p]), p)
        habit = GROUP_HABITS[groups[pid]][0] if pid in groups else ScanHabit()
        day = dt.datetime(2026, 5, 4, 7, 30) + dt.timedelta(days=int(rng.integers(0, 20)))
        for d in range(drives):
            start = (day + dt.timedelta(days=d * days_between_drives,
                                        hours=float(rng.uniform(0, 9)))).replace(
                microsecond=int(rng.uniform(0.2, 0.8) * 1e6))
            route = Route(lat0 + rng.uniform(-0.02, 0.02), lon0 + rng.uniform(-0.02, 0.02),
                          float(rng.uniform(0, 360)))
            specs.append(DriveSpec(pid, f"drive_{d + 1:02d}", start, zone, duration_s, fps, size,
                                   style, route,
                                   int(rng.integers(0, 2**31)), segment_s, chosen, vehicle,
                                   habit, driver))
    return specs


def _write_participants(out: Path, groups: dict[str, str]) -> None:
    """participants.csv beside the participant folders, as a study would keep it."""
    with open(out / "participants.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["participant_id", "group", "field_loss_side"])
        for pid, group in groups.items():
            writer.writerow([pid, group, GROUP_HABITS[group][1]])


def simulate(out: str | Path, participants: int = 1, drives: int = 1, seed: int = 0,
             size: tuple[int, int] = (960, 540), fps: float = 30.0, duration_s: float = 20.0,
             segment_s: float | None = None, preset: str = "default",
             on_drive: Callable[[str], None] | None = None,
             workers: int = 1, groups: tuple[str, ...] = (),
             days_between_drives: float = 3.0) -> dict[str, list[dict[str, object]]]:
    """Write the cohort under `out`, `out/truth/*.parquet` and the study's map `out/map.osm`;
    returns the truth rows.

    `groups` (names of GROUP_HABITS): participants are split among them in turn, each group
    scanning its own way, and `out/participants.csv` says who is in which. Drives render in
    `workers` spawned processes; the result is the same for any number.
    """
    out = Path(out)
    rng = np.random.default_rng(seed)
    unknown = set(groups) - set(GROUP_HABITS)
    if unknown:
        raise ValueError(f"unknown group(s) {sorted(unknown)}; known: {', '.join(GROUP_HABITS)}")
    membership = participant_groups(participants, groups)
    specs = drive_specs(participants, drives, rng, size, fps, duration_s, segment_s, preset, seed,
                   membership, days_between_drives)
    if membership:
        out.mkdir(parents=True, exist_ok=True)
        _write_participants(out, membership)
    for spec in specs:
        if spec.folder == "drive_01":
            (out / spec.participant_id).mkdir(parents=True, exist_ok=True)
            (out / spec.participant_id / "profile.toml").write_text(profile_toml(spec))
    truth: dict[str, list[dict[str, object]]] = {}
    by_drive: dict[str, dict[str, list[dict[str, object]]]] = {}
    if workers > 1 and len(specs) > 1:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(write_drive, out, spec): spec.drive_id for spec in specs}
            for future in as_completed(futures):
                by_drive[futures[future]] = future.result()
                if on_drive:
                    on_drive(futures[future])
    else:
        for spec in specs:
            by_drive[spec.drive_id] = write_drive(out, spec)
            if on_drive:
                on_drive(spec.drive_id)
    for spec in specs:
        for table, rows in by_drive[spec.drive_id].items():
            truth.setdefault(table, []).extend(rows)
    _write_truth(out, truth, rng)
    write_map(specs, out / MAP_NAME)
    return truth


def write_map(specs: list[DriveSpec], out: Path) -> Path:
    """The study's OpenStreetMap file: every drive's roads, controls tagged as the map says."""
    world = OsmWorld()
    for spec in specs:
        plan, _ = planned_drive(spec)
        add_drive(world, plan.path, plan.intersections, spec.route, spec.drive_id)
    return write_osm(world, out)


def _write_truth(out: Path, truth: dict[str, list[dict[str, object]]],
                 rng: np.random.Generator) -> None:
    folder = out / "truth"
    folder.mkdir(parents=True, exist_ok=True)
    for table, rows in truth.items():
        if rows:
            pq.write_table(pa.Table.from_pylist(rows), folder / f"{table}.parquet")
    with open(out / "marks.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["mark_id", "lat", "lon", "label"])
        for mark in truth.get("marks", []):
            north_m, east_m = rng.normal(0, MARK_ERROR_M / 2, 2)
            lon, lat, _ = GEOD.fwd(float(mark["lon"]), float(mark["lat"]),
                                   np.degrees(np.arctan2(east_m, north_m)),
                                   np.hypot(east_m, north_m))
            writer.writerow([mark["mark_id"], f"{lat:.7f}", f"{lon:.7f}", "simulated"])
