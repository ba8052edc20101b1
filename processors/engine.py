"""`drivelake process`: plan windows, decode each once, feed every processor, write atomically.

Windows are the visits (merged where they overlap) when marks exist, else whole drives;
`--full` takes whole drives. Work fans out over drives on an executor (`processors.executors`:
a spawn-based process pool by default, or dask). Workers write each drive's result files into
the lake's staging folder, which no table reads; this process, holding the writer lock,
commits them by atomic rename (one file per drive per table) and records each processor run
in `runs`. A processor whose code version, parameters and windows are unchanged since its
last successful run on a drive is skipped.
"""

from __future__ import annotations

import datetime as dt
import shutil
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from drivelake.ingest.profile import Profile, ProfileError, load_profile
from drivelake.media.video import VideoError, iter_window
from drivelake.processors.base import DriveContext, Processor
from drivelake.processors.executors import check_executor, make_executor
from drivelake.processors.model_cache import ModelError
from drivelake.processors.registry import PROCESSORS
from drivelake.warehouse import Lake, RunLog, connect, params_hash
from drivelake.warehouse.derive import refresh


@dataclass
class CameraFrames:
    files: list[str]
    fps: float
    width_px: int
    height_px: int
    pts_s: np.ndarray
    segment: np.ndarray
    ts_s: np.ndarray
    dist_m: np.ndarray
    speed_mps: np.ndarray


@dataclass
class DriveJob:
    participant_id: str
    drive_id: str
    drive_date: dt.date
    profile: Profile | None  # None where it could not be read (see `error`)
    cameras: dict[str, CameraFrames]
    windows: list[tuple[int, int]]  # scene frame ranges
    processors: list[str]
    stamps: dict[str, str] = field(default_factory=dict)  # processor -> params hash in force
    lake_root: str = ""
    staging: str = ""  # where the worker writes result files for the parent to commit
    error: str = ""  # why the drive cannot be processed at all


@dataclass
class ProcessorResult:
    name: str
    status: str  # ok | no_input (the drive has no video for it) | failed
    message: str = ""
    tables: dict[str, pa.Table] = field(default_factory=dict)
    duration_s: float = 0.0
    staged: dict[str, str] = field(default_factory=dict)  # table -> file awaiting commit


def merge_windows(ranges: Iterable[tuple[int, int]]) -> list[tuple[int, int]]:
    """Union of [first, last] frame ranges, sorted and non-overlapping."""
    merged: list[list[int]] = []
    for first, last in sorted(ranges):
        if merged and first <= merged[-1][1] + 1:
            merged[-1][1] = max(merged[-1][1], last)
        else:
            merged.append([first, last])
    return [(a, b) for a, b in merged]


def cabin_windows(scene_windows: list[tuple[int, int]], scene_ts_s: np.ndarray,
                  cabin_ts_s: np.ndarray) -> list[tuple[int, int]]:
    """The cabin frames spanning the same drive-clock time as each scene window.

    Whole drive where either clock is unfitted at a window's ends.
    """
    last = len(cabin_ts_s) - 1
    ok = np.isfinite(cabin_ts_s)
    if not ok.all() or not np.all(np.diff(cabin_ts_s) > 0):
        return [(0, last)]
    out = []
    for first, end in scene_windows:
        t0, t1 = scene_ts_s[first], scene_ts_s[end]
        if not (np.isfinite(t0) and np.isfinite(t1)):
            return [(0, last)]
        out.append((int(np.clip(np.searchsorted(cabin_ts_s, t0, "left"), 0, last)),
                    int(np.clip(np.searchsorted(cabin_ts_s, t1, "right") - 1, 0, last))))
    return merge_windows(out)


def _camera_frames(con, drive_id: str, camera: str, row: dict[str, Any]) -> CameraFrames | None:
    data = con.execute("""SELECT pts_s, segment, epoch(ts_utc), dist_m, speed_mps FROM frames
                          WHERE drive_id = ? AND camera = ? ORDER BY frame""",
                       [drive_id, camera]).fetchnumpy()
    files = row.get(f"{camera}_files")
    if not files or not len(data["pts_s"]):
        return None
    as_float = {k: np.asarray(v, dtype=np.float64) for k, v in data.items() if k != "segment"}
    return CameraFrames(list(files), float(row[f"{camera}_fps"]), int(row[f"{camera}_width_px"]),
                        int(row[f"{camera}_height_px"]), as_float["pts_s"],
                        np.asarray(data["segment"], dtype=np.int64), as_float["epoch(ts_utc)"],
                        as_float["dist_m"], as_float["speed_mps"])


def plan(lake: Lake, only: list[str] | None = None, full: bool = False,
         force: bool = False) -> tuple[list[DriveJob], list[str], list[DriveJob]]:
    """Jobs for every drive with something to do, one line per drive that was skipped, and
    the jobs that cannot run (their `error` says why: an unusable profile)."""
    names = only or list(PROCESSORS)
    for name in names:
        if name not in PROCESSORS:
            raise ValueError(f"--only: unknown processor {name!r}; known: {', '.join(PROCESSORS)}")
    con = connect(lake)
    drives = con.sql("SELECT * FROM drives ORDER BY participant_id, drive_id").to_arrow_table()
    visits = con.execute("""SELECT drive_id, start_frame, end_frame FROM visits
                            WHERE reason IS NULL""").fetchall()
    done = {(r[0], r[1]): (r[2], r[3]) for r in con.execute("""
        SELECT drive_id, step, arg_max(params_hash, started_utc), arg_max(code_version, started_utc)
        FROM runs WHERE status IN ('ok', 'no_input') AND drive_id IS NOT NULL GROUP BY 1, 2
        """).fetchall()}
    jobs, notes, broken = [], [], []
    for row in drives.to_pylist():
        drive_id = row["drive_id"]
        try:
            profile = load_profile(row["profile_file"])
        except ProfileError as exc:
            broken.append(DriveJob(row["participant_id"], drive_id, row["drive_date"], None, {},
                                   [], names, {n: "" for n in names}, error=str(exc)))
            continue
        cameras = {c: f for c in ("scene", "cabin") if (f := _camera_frames(con, drive_id, c, row))}
        if "scene" not in cameras:
            notes.append(f"{drive_id}: no scene frames in the lake; skipped")
            continue
        n = len(cameras["scene"].pts_s)
        windows = [(0, n - 1)] if full else merge_windows(
            (max(0, a), min(n - 1, b)) for d, a, b in visits if d == drive_id) or [(0, n - 1)]
        job = DriveJob(row["participant_id"], drive_id, row["drive_date"], profile, cameras,
                       windows, [])
        for name in names:
            cls = PROCESSORS[name]
            stamp = params_hash({"inputs": cls.stamp_for(profile.camera(cls.camera),
                                                          profile.overrides(name)),
                                 "windows": windows, "source": row["source_hash"]})
            if not force and done.get((drive_id, name)) == (stamp, f"{name}:{cls.version}"):
                continue
            job.processors.append(name)
            job.stamps[name] = stamp
        if job.processors:
            jobs.append(job)
        else:
            notes.append(f"{drive_id}: current")
    return jobs, notes, broken


def process_drive(job: DriveJob) -> tuple[str, list[ProcessorResult]]:
    """Decode each window once per camera and run the job's processors over it."""
    results = []
    for camera in ("scene", "cabin"):
        names = [n for n in job.processors if PROCESSORS[n].camera == camera]
        frames = job.cameras.get(camera)
        if not names:
            continue
        if frames is None:  # a drive property (no cabin camera fitted), not a failure
            results += [ProcessorResult(n, "no_input", f"no {camera} video") for n in names]
            continue
        ctx = DriveContext(job.participant_id, job.drive_id, camera, frames.fps, frames.width_px,
                           frames.height_px, frames.ts_s, frames.dist_m, frames.speed_mps,
                           job.profile.camera(camera))
        live: dict[str, Processor] = {}
        for name in names:
            try:
                live[name] = PROCESSORS[name](ctx, job.profile.overrides(name))
            except (ValueError, FileNotFoundError, ModelError) as exc:
                results.append(ProcessorResult(name, "failed", f"{job.drive_id}: {name}: {exc}"))
        t0 = time.perf_counter()
        problems = []
        n_seen = 0
        windows = job.windows if camera == "scene" else cabin_windows(
            job.windows, job.cameras["scene"].ts_s, frames.ts_s)
        for first, last in windows:
            try:
                for frame in iter_window(frames.files, frames.pts_s, frames.segment, first, last):
                    gray = frame.gray()
                    wanted = any(p.wants_colour(frame.index) for p in live.values())
                    bgr = frame.bgr() if wanted else None
                    for proc in live.values():
                        proc.frame(frame.index, gray, bgr)
                    n_seen += 1
            except VideoError as exc:
                problems.append(f"window {first}-{last}: {exc}")
        elapsed = time.perf_counter() - t0
        if problems and not n_seen:  # nothing decodable: a failure, not an empty result
            results += [ProcessorResult(n, "failed", f"{job.drive_id}: {camera}: {problems[0]}")
                        for n in live]
            continue
        for name, proc in live.items():
            try:
                tables = proc.finish(windows)
                results.append(ProcessorResult(name, "ok", "; ".join(problems), tables, elapsed))
            except Exception as exc:  # one processor's bug must not lose the others' work
                results.append(ProcessorResult(name, "failed", f"{job.drive_id}: {name}: {exc!r} "
                                               f"{traceback.format_exc(limit=2)}", {}, elapsed))
    return job.drive_id, results


def process_and_stage(job: DriveJob) -> tuple[str, list[ProcessorResult]]:
    """The worker's side: process the drive and write its result files into the staging
    folder (in the lake, invisible to readers); the parent commits them."""
    drive_id, results = process_drive(job)
    lake = Lake(job.lake_root)
    staging = Path(job.staging)
    for result in results:
        if result.status == "ok":
            result.staged = {table: str(lake.stage_drive(table, data, staging / result.name,
                                                         drive_id))
                             for table, data in result.tables.items()}
            result.tables = {}
    return drive_id, results


def _outcome_results(job: DriveJob, outcome) -> list[ProcessorResult]:
    if isinstance(outcome, BaseException):  # the whole job died (worker lost, decode crash)
        message = f"{job.drive_id}: {type(outcome).__name__}: {outcome}"
        return [ProcessorResult(name, "failed", message) for name in job.processors]
    return outcome[1]


def run(lake: Lake, only: list[str] | None = None, full: bool = False, workers: int = 1,
        force: bool = False, echo: Callable[[str], None] = print, progress: bool = True,
        executor: str = "local", scheduler: str | None = None) -> int:
    """Process the lake and print a per-drive, per-processor summary; returns the number of
    failed processor runs (a drive without a cabin video is `no_input`, not a failure)."""
    check_executor(executor)
    jobs, notes, broken = plan(lake.require(), only, full, force)
    for note in notes:
        echo(f"note: {note}")
    summary: dict[str, dict[str, str]] = {}
    failures = 0
    with lake.writer():
        staging = lake.staging_dir()
        for job in jobs:
            job.lake_root, job.staging = str(lake.root), str(staging)
        runs = RunLog(lake)

        def record(job: DriveJob, result: ProcessorResult) -> None:
            nonlocal failures
            if result.status == "failed":
                failures += 1
                echo(f"error: {result.message.splitlines()[0]}")
            elif result.message:
                echo(f"{'note' if result.status == 'no_input' else 'warning'}: "
                     f"{job.drive_id}: {result.name}: {result.message}")
            summary.setdefault(job.drive_id, {})[result.name] = result.status
            cls = PROCESSORS[result.name]
            scene = job.cameras.get("scene")
            runs.add(step=result.name, status=result.status, participant_id=job.participant_id,
                     drive_id=job.drive_id, code_version=f"{cls.name}:{cls.version}",
                     params=job.stamps[result.name], source=",".join(scene.files) if scene else "",
                     duration_s=result.duration_s, message=result.message[:2000])

        for job in broken:
            for name in job.processors:
                record(job, ProcessorResult(name, "failed", job.error))
        outcomes = make_executor(executor, workers, len(jobs), scheduler).map_unordered(
            process_and_stage, jobs)
        for job, outcome in tqdm(outcomes, total=len(jobs), desc="process", unit="drive",
                                 disable=not progress):
            for result in _outcome_results(job, outcome):
                if result.status == "ok":
                    for table, path in result.staged.items():
                        lake.commit_drive(table, Path(path), job.participant_id, job.drive_date,
                                          job.drive_id)
                record(job, result)
        shutil.rmtree(staging, ignore_errors=True)
        _refresh_derived(lake, runs, echo)
    for line in summary_lines(summary, only or list(PROCESSORS)):
        echo(line)
    return failures


def _refresh_derived(lake: Lake, runs: RunLog, echo: Callable[[str], None]) -> None:
    rewritten = refresh(lake, echo, runs)
    if rewritten:
        n_views = sum(len(v) for v in rewritten.values())
        echo(f"derived tables: {n_views} rewritten over {len(rewritten)} drive(s)")


def summary_lines(summary: dict[str, dict[str, str]], names: list[str]) -> list[str]:
    """One row per drive that was worked on: each processor's outcome (`-`: current)."""
    if not summary:
        return []
    width = max(len(d) for d in summary)
    lines = [f"{'drive':<{width}}  " + "  ".join(f"{n:<9}" for n in names)]
    for drive_id in sorted(summary):
        lines.append(f"{drive_id:<{width}}  " + "  ".join(
            f"{summary[drive_id].get(n, '-'):<9}" for n in names))
    return lines
