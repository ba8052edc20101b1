"""Ingest raw drives into the lake: discover, read overlays, fit the clock, write base tables.

Each drive is independent: one that cannot be read is reported (one line naming the file and
the problem) and the others go on. A drive's files are replaced atomically, `drives` last, so
a crash leaves the previous state readable.
"""

from __future__ import annotations

import datetime as dt
import time
import zoneinfo
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from drivelake.ingest.calibrate import write_calibration
from drivelake.ingest.clock import ClockFit, fit_clock
from drivelake.ingest.discover import (
    DriveSource,
    camera_files,
    discover,
    first_video_without_profile,
)
from drivelake.ingest.drive_clock import (
    START_UTC_FILE,
    ClockChoice,
    ClockSourceError,
    clock_without_overlay,
    coarse_start,
    image_sequence_clock,
    log_speed_track,
)
from drivelake.ingest.drivelog import DriveLog, DriveLogError, read_drive_log
from drivelake.ingest.motion_signal import MotionSignal
from drivelake.ingest.overlay.parse import parse_clock
from drivelake.ingest.overlay.reader import OverlayRead, read_overlay
from drivelake.ingest.overlay_positions import OVERLAY_SOURCE, overlay_waypoints
from drivelake.ingest.participants import ParticipantsError, import_participants, participants_file
from drivelake.ingest.privacy import (
    PRIVATE_FLAG,
    ZoneError,
    Zones,
    lake_zones,
    private_fixes,
    profile_zones,
    write_zones,
)
from drivelake.ingest.profile import PROFILE_NAME, CameraSpec, Profile, ProfileError, load_profile
from drivelake.ingest.speed import SpeedTrack, speed_track
from drivelake.media.video import (
    VideoError,
    VideoInfo,
    fingerprint,
    is_image_sequence,
    iter_frames,
    probe,
)
from drivelake.warehouse import Lake, RunLog, params_hash
from drivelake.warehouse.derive import refresh
from drivelake.warehouse.schemas import UTC_TS, WAYPOINTS

INGEST_VERSION: Final = "ingest-4"  # bump when the same input would give other rows


class DriveError(RuntimeError):
    """A drive that cannot be ingested; the message names the file and the problem."""


@dataclass
class CameraResult:
    files: list[Path]
    info: VideoInfo
    read: OverlayRead | None  # None: no overlay read on this camera
    clock: ClockFit
    speed: SpeedTrack
    pts_s: np.ndarray
    segment: np.ndarray
    clock_choice: ClockChoice | None = None  # the scene camera's
    decode_error: str | None = None


@dataclass
class IngestReport:
    ingested: list[str] = field(default_factory=list)
    current: list[str] = field(default_factory=list)  # skipped: already ingested from these bytes
    failed: list[str] = field(default_factory=list)  # one line each
    problems: list[str] = field(default_factory=list)  # drive ingested, but with this caveat


def _utc_array(utc_s: np.ndarray) -> pa.Array:
    micros = np.where(np.isnan(utc_s), 0, np.round(utc_s * 1e6)).astype(np.int64)
    return pa.array(micros, type=pa.int64(), mask=np.isnan(utc_s)).cast(UTC_TS)


def _local_array(shown: list[dt.datetime | None]) -> pa.Array:
    return pa.array(shown, type=pa.timestamp("us"))


def _decode_plain(files: list[Path], bar: tqdm,
                  motion: MotionSignal | None) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Container times and segments of every frame (feeding `motion`), and a decode error
    part-way (the frames before it are kept)."""
    pts, seg = [], []
    try:
        for frame in iter_frames(files):
            pts.append(frame.pts_s)
            seg.append(frame.segment)
            if motion is not None:
                motion.push(frame.gray(), frame.pts_s)
            bar.update()
    except VideoError as exc:
        if not pts:
            raise
        return np.asarray(pts), np.asarray(seg, np.int16), str(exc)
    return np.asarray(pts), np.asarray(seg, np.int16), None


def _motion_signal(spec: CameraSpec, info: VideoInfo) -> MotionSignal:
    """The image motion measure the profile allows: on the road ahead where it gives the
    horizon (down to the hood: the ego mask's hood row, else the stop-line box's bottom, else
    the frame's), else over the whole frame or its `[scene.motion]` rows."""
    if not info.height_px:
        return MotionSignal()
    scale = info.height_px / spec.size_px[1]
    rows = spec.motion_rows_px
    horizon = spec.geometry.horizon_row_px
    hood = next((row for row in (spec.ego_mask.hood_row_px if spec.ego_mask else None,
                                 spec.stopline_box_px[3] if spec.stopline_box_px else None)
                 if row is not None), spec.size_px[1])
    return MotionSignal(None if rows is None else (int(rows[0] * scale), int(rows[1] * scale)),
                        None if horizon is None else (horizon * scale, int(hood * scale)))


def _read_scene_without_overlay(files: list[Path], infos: list[VideoInfo], profile: Profile,
                                log: DriveLog | None, folder: Path,
                                bar: tqdm) -> tuple[CameraResult, list[str]]:
    spec = profile.camera("scene")
    stills = is_image_sequence(files)
    motion = None if stills else _motion_signal(spec, infos[0])
    pts, seg, decode_error = _decode_plain(files, bar, motion)
    try:
        if motion is None:
            clock, choice = image_sequence_clock(files[: len(pts)], profile)
            problems = []
            first = np.flatnonzero(np.isfinite(clock.utc_s))[0]
            pts = clock.utc_s - clock.utc_s[first]  # container time of a still: its capture time
        else:
            clock, choice, problems = clock_without_overlay(
                pts, motion, log, profile, files, folder, infos[0].creation_time)
    except ClockSourceError as exc:
        raise DriveError(str(exc)) from None
    speed = log_speed_track(clock.utc_s, log)
    return CameraResult(files, infos[0], None, clock, speed, pts, seg, choice,
                        decode_error), problems


def _nearest_date(read: OverlayRead, hint_utc: dt.datetime, time_zone: str) -> dt.date:
    """The local date on which the overlay's first time of day lies nearest the hint."""
    local = hint_utc.astimezone(zoneinfo.ZoneInfo(time_zone)).replace(tzinfo=None)
    shown = read.first_time_of_day()
    return min((local.date() + dt.timedelta(days=d) for d in (-1, 0, 1)),
               key=lambda day: abs(dt.datetime.combine(day, shown) - local))


def _date_hint(profile: Profile, files: list[Path], folder: Path,
               log: DriveLog | None) -> tuple[dt.datetime, str] | None:
    """A rough UTC time of the drive, for an overlay that shows no date: the container's
    creation_time, the file name, start_utc.txt, else the drive log's first fix."""
    try:
        coarse = coarse_start(profile, files, folder, probe(files[0]).creation_time, [])
    except ClockSourceError:  # a garbled start_utc.txt: the error then says what to add
        coarse = None
    if coarse is not None:
        return coarse[1], coarse[0]
    fixes = [w.ts_utc for w in (log.waypoints if log else []) if w.usable]
    return (fixes[0], "the drive log") if fixes else None


def _read_camera(files: list[Path], profile: Profile, camera: str, bar: tqdm,
                 scene: CameraResult | None = None,
                 date_hint: Callable[[], tuple[dt.datetime, str] | None] | None = None
                 ) -> CameraResult:
    """Read one camera whose clock is its own overlay or, without one, the scene's (by
    container time, assumed to start together: flagged `no_overlay`). `date_hint` dates an
    overlay that shows only the time of day."""
    spec = profile.camera(camera)
    infos = [probe(f) for f in files]
    bar.reset(total=sum(i.n_frames for i in infos) or None)
    bar.set_description(f"{camera}")
    if spec.overlay is None:
        assert scene is not None
        pts, seg, decode_error = _decode_plain(files, bar, None)
        utc = np.interp(pts, scene.pts_s, scene.clock.utc_s)
        clock = ClockFit(np.interp(pts, scene.pts_s, scene.clock.local_s), utc,
                         ["no_overlay"] * len(pts), 0, 0, 0)
        speed = speed_track(None, utc, profile.max_speed_mps, profile.max_accel_mps2)
        return CameraResult(files, infos[0], None, clock, speed, pts, seg,
                            decode_error=decode_error)
    read = read_overlay(files, spec, on_frame=lambda _f: bar.update())
    times, dated_by = read.overlay_times(), ""
    if read.time_only() and date_hint is not None and (hint := date_hint()) is not None:
        times = read.overlay_times(on_date := _nearest_date(read, hint[0], profile.time_zone))
        dated_by = f"; the overlay shows no date: {on_date} from {hint[1]}"
    clock = fit_clock(times, read.pts_s, read.segment, profile.time_zone, read.unsure("clock"))
    speed = speed_track(read.speed_runs, clock.utc_s, profile.max_speed_mps,
                        profile.max_accel_mps2, spec.overlay.speed_lag_s)
    ok_share = float(np.mean([f == "ok" for f in clock.time_flag])) if clock.time_flag else 0.0
    choice = ClockChoice("overlay", f"{clock.n_ticks} second ticks; time read on "
                                    f"{ok_share:.0%} of frames{dated_by}", round(ok_share, 4))
    return CameraResult(files, infos[0], read, clock, speed, read.pts_s, read.segment, choice,
                        read.decode_error)


def _uses_overlay(profile: Profile) -> bool:
    return profile.camera("scene").overlay is not None and profile.clock.source in ("auto",
                                                                                   "overlay")


def _frames_table(camera: str, result: CameraResult, keys: dict[str, str],
                  dist_m: np.ndarray) -> pa.Table:
    n = len(result.clock.utc_s)
    pts, segment = result.pts_s, result.segment
    shown = result.read.overlay_times() if result.read else [None] * n
    return pa.table({
        "participant_id": [keys["participant_id"]] * n, "drive_id": [keys["drive_id"]] * n,
        "camera": [camera] * n, "frame": np.arange(n, dtype=np.int64),
        "segment": segment, "pts_s": pts, "overlay_time": _local_array(shown),
        "time_flag": result.clock.time_flag, "ts_utc": _utc_array(result.clock.utc_s),
        "overlay_speed": pa.array(result.speed.overlay_speed,
                                  mask=np.isnan(result.speed.overlay_speed), type=pa.float32()),
        "speed_mps": pa.array(result.speed.speed_mps, mask=np.isnan(result.speed.speed_mps),
                              type=pa.float32()),
        "speed_flag": result.speed.speed_flag,
        "dist_m": pa.array(dist_m, mask=np.isnan(dist_m), type=pa.float64()),
        "time_conf": _confidence(result.read, "clock", n),
        "speed_conf": _confidence(result.read, "speed", n),
    })


def _confidence(read: OverlayRead | None, field: str, n: int) -> pa.Array:
    """The recogniser's confidence in each frame's reading of `field`; NULL where nothing was
    read (no overlay, no such box, or nothing legible)."""
    score = read.confidence(field) if read is not None else np.full(n, np.nan)
    return pa.array(score, mask=np.isnan(score), type=pa.float32())


def _waypoints_table(log: DriveLog | None, keys: dict[str, str],
                     zones: list[Zones]) -> pa.Table:
    """The log's fixes; those in a home zone (or whose line to a neighbour crosses one) kept
    without position, speed or use."""
    waypoints = [] if log is None else log.waypoints
    lat = np.array([w.lat_deg for w in waypoints], dtype=float)
    lon = np.array([w.lon_deg for w in waypoints], dtype=float)
    private = np.zeros(len(waypoints), dtype=bool)
    for found in zones:
        private |= private_fixes(lat, lon, found.of(keys["participant_id"]))
    source = OVERLAY_SOURCE if log is not None and log.log_format == OVERLAY_SOURCE else "log"
    rows = [{**keys, "seq": w.seq, "ts_utc": w.ts_utc, "lat_deg": w.lat_deg,
             "lon_deg": w.lon_deg, "log_speed_mps": w.log_speed_mps,
             "log_course_deg": w.log_course_deg, "flag": w.flag, "usable": w.usable,
             "source": source}
            if not hidden else
            {**keys, "seq": w.seq, "ts_utc": w.ts_utc, "lat_deg": None, "lon_deg": None,
             "log_speed_mps": None, "log_course_deg": None, "flag": PRIVATE_FLAG,
             "usable": False, "source": source}
            for w, hidden in zip(waypoints, private.tolist(), strict=True)]
    if not rows:
        return WAYPOINTS.schema.empty_table()
    return pa.Table.from_pylist(rows, schema=WAYPOINTS.schema)


def _camera_columns(prefix: str, result: CameraResult | None,
                    fingerprints: dict[Path, str | None]) -> dict[str, object]:
    if result is None:
        return {}
    return {f"{prefix}_files": [str(Path(f).resolve()) for f in result.files],
            f"{prefix}_fingerprints": [fingerprints[f] for f in result.files],
            f"{prefix}_codec": result.info.codec,
            f"{prefix}_fps": None if is_image_sequence(result.files) else result.info.fps,
            f"{prefix}_width_px": result.info.width_px,
            f"{prefix}_height_px": result.info.height_px,
            f"{prefix}_frames": len(result.clock.utc_s)}


def _clock_hint(read: OverlayRead | None) -> str:
    """What to fix in the profile when no frame gave a usable time."""
    texts = [r.text for r in read.clock_runs] if read else []
    if any(parse_clock(t, fallback_date=dt.date(2000, 1, 1)).flag == "ok" for t in texts):
        return ("the clock box shows a time but no date: add [scene.overlay] date_box_px, or "
                "give the date by a drive log, a container creation_time, [clock] "
                f"file_time_pattern or {START_UTC_FILE}")
    shown = f"; it reads {texts[0]!r}" if texts and texts[0] else ""
    return f"check [scene.overlay] clock_box_px{shown}"


def _camera_problems(camera: str, result: CameraResult) -> list[str]:
    out = []
    if result.decode_error:
        out.append(result.decode_error)
    files = result.files[0] if len(result.files) == 1 else result.files[0].parent
    clock = result.clock
    n = len(clock.time_flag)
    unreadable = sum(f == "unreadable" for f in clock.time_flag)
    if result.read and unreadable:
        out.append(f"{files}: {camera} overlay time unreadable on {unreadable}/{n} frames "
                   f"(clock bridged by the fit)")
    if clock.n_rejected_frames:
        out.append(f"{files}: {camera} overlay time rejected on {clock.n_rejected_frames} frames "
                   f"(off the fitted clock)")
    bad_speed = sum(f in ("out_of_range", "accel") for f in result.speed.speed_flag)
    if bad_speed:
        out.append(f"{files}: {camera} overlay speed rejected on {bad_speed}/{n} frames")
    return out


def _span(start: dt.datetime, end: dt.datetime) -> str:
    return f"{start:%Y-%m-%d %H:%M:%S}-{end:%H:%M:%S} UTC" if start.date() == end.date() else (
        f"{start:%Y-%m-%d %H:%M:%S} - {end:%Y-%m-%d %H:%M:%S} UTC")


def log_overlap_problems(log: DriveLog, start_utc: dt.datetime,
                         end_utc: dt.datetime) -> list[str]:
    """The log's usable time span checked against the video's: none in common is an error
    (a wrong camera clock or time zone, or another drive's log); a part in common a warning
    with the share of the video the log covers (each fix covering half the log's spacing either
    side, so a sparse log's last fix before the video ends is no gap). Fixes outside the video
    stay in the lake, but the views never make a visit of them."""
    times = [w.ts_utc for w in log.waypoints if w.usable]
    if not times:
        return []
    log_start, log_end = min(times), max(times)
    stamps_s = sorted(t.timestamp() for t in times)
    spacing_s = float(np.median(np.diff(stamps_s))) if len(stamps_s) > 1 else 0.0
    reach = dt.timedelta(seconds=spacing_s / 2)  # a 0.5 Hz log cannot cover the video's last second
    video_s = max((end_utc - start_utc).total_seconds(), 1e-6)
    common_s = (min(end_utc, log_end) - max(start_utc, log_start)).total_seconds()
    spans = f"log {_span(log_start, log_end)}, video {_span(start_utc, end_utc)}"
    if common_s < 0 or (common_s == 0 and video_s > 1e-6):
        raise DriveError(f"{log.path}: the drive log does not overlap the video ({spans}); "
                         f"check the camera clock and the profile's time_zone, or move the log "
                         f"to its own drive")
    covered_s = (min(end_utc, log_end + reach) - max(start_utc, log_start - reach)).total_seconds()
    share = min(1.0, covered_s / video_s)
    if share < 0.999:
        return [f"{log.path}: the drive log covers {share:.0%} of the video ({spans}); "
                f"marks passed outside it give no visit"]
    return []


def file_fingerprints(src: DriveSource) -> dict[Path, str | None]:
    """The content fingerprint of every input file of a drive (read once per ingest)."""
    files = [src.profile_file, *src.videos] + ([src.log_file] if src.log_file else [])
    return {f: fingerprint(f) if f.exists() else None for f in files}


def source_hash(fingerprints: dict[Path, str | None], profile: Profile,
                zones: list[Zones] = ()) -> str:
    """What a drive's ingest depends on: code version, the fingerprint of every video and log,
    the profile's overlay, clock and file sections (a processor's section edited leaves
    the frames as they are), and the home zones in force."""
    return params_hash({"version": INGEST_VERSION, "profile": profile.ingest_sections(),
                        "files": {f.name: fp for f, fp in fingerprints.items()
                                  if f.name != PROFILE_NAME},
                        **({"zones": sorted(z.fingerprint() for z in zones)} if zones else {})})


def _current_sources(lake: Lake) -> dict[str, tuple[str, str]]:
    """source_dir -> (source_hash, drive_id) of the drives already in the lake."""
    drives = lake.read("drives").select(["source_dir", "source_hash", "drive_id"]).to_pylist()
    return {d["source_dir"]: (d["source_hash"], d["drive_id"]) for d in drives}


def ingest_drive(src: DriveSource, lake: Lake, progress: bool = True,
                 fingerprints: dict[Path, str | None] | None = None,
                 profile: Profile | None = None,
                 zones: list[Zones] = ()) -> tuple[str, list[str]]:
    """Ingest one drive (`zones`: the home zones whose positions it must not keep); returns
    its drive_id and the problems it was ingested with."""
    fingerprints = fingerprints if fingerprints is not None else file_fingerprints(src)
    if profile is None:
        try:
            profile = load_profile(src.profile_file)
        except ProfileError as exc:
            raise DriveError(str(exc)) from None
    problems: list[str] = []
    scene_files = camera_files(src.videos, profile.camera("scene").file_glob)
    if not scene_files:
        raise DriveError(f"{src.folder}: no scene video matching "
                         f"{profile.camera('scene').file_glob!r}")
    log: DriveLog | None = None
    if src.log_file is not None:
        try:
            log = read_drive_log(src.log_file, profile.max_speed_mps)
            problems += log.problems()
        except DriveLogError as exc:
            problems.append(f"{exc}; waypoints left empty")
    with tqdm(total=None, unit="frame", leave=False, disable=not progress) as bar:
        try:
            if _uses_overlay(profile) and not is_image_sequence(scene_files):
                scene = _read_camera(scene_files, profile, "scene", bar, date_hint=lambda: (
                    _date_hint(profile, scene_files, src.folder, log)))
            else:
                scene, clock_problems = _read_scene_without_overlay(
                    scene_files, [probe(f) for f in scene_files], profile, log, src.folder, bar)
                problems += clock_problems
        except VideoError as exc:
            raise DriveError(str(exc)) from None
        if np.isnan(scene.clock.utc_s).all():
            raise DriveError(f"{scene_files[0]}: scene overlay time unreadable on every frame "
                             f"({_clock_hint(scene.read)})")
        cabin = None
        if "cabin" in profile.cameras:
            cabin_files = camera_files(src.videos, profile.cameras["cabin"].file_glob)
            if not cabin_files:
                problems.append(f"{src.folder}: no cabin video matching "
                                f"{profile.cameras['cabin'].file_glob!r}")
            else:
                try:
                    cabin = _read_camera(cabin_files, profile, "cabin", bar, scene)
                except VideoError as exc:
                    problems.append(f"{exc} (cabin left out)")
    if src.log_file is None:
        log = overlay_waypoints(scene.read, scene.clock.utc_s, str(scene_files[0]))
        problems.append(f"{src.folder}: no drive log (*.csv, *.tsv, *.gpx or *.nmea); " + (
            "waypoints left empty" if log is None else
            f"{len(log.waypoints)} waypoints from the positions the scene overlay shows"))
    problems += _camera_problems("scene", scene)
    if cabin is not None:
        problems += _camera_problems("cabin", cabin)
    valid = np.flatnonzero(~np.isnan(scene.clock.utc_s))
    start_utc = dt.datetime.fromtimestamp(float(scene.clock.utc_s[valid[0]]), dt.UTC)
    end_utc = dt.datetime.fromtimestamp(float(scene.clock.utc_s[valid[-1]]), dt.UTC)
    if log is not None and log.log_format != OVERLAY_SOURCE:
        problems += log_overlap_problems(log, start_utc, end_utc)
    drive_id = f"{src.participant_id}_{start_utc.strftime('%Y%m%dT%H%M%S')}"
    drive_date = start_utc.astimezone(zoneinfo.ZoneInfo(profile.time_zone)).date()
    keys = {"participant_id": src.participant_id, "drive_id": drive_id}
    scene_dist = scene.speed.dist_m
    tables = {"waypoints": _waypoints_table(log, keys, list(zones)),
              "frames": _frames_table("scene", scene, keys, scene_dist)}
    if cabin is not None:
        ok = ~np.isnan(scene.clock.utc_s) & ~np.isnan(scene_dist)
        cabin_dist = (np.interp(cabin.clock.utc_s, scene.clock.utc_s[ok], scene_dist[ok])
                      if ok.any() else np.full(len(cabin.clock.utc_s), np.nan))
        cabin_dist[np.isnan(cabin.clock.utc_s)] = np.nan
        tables["frames"] = pa.concat_tables(
            [tables["frames"], _frames_table("cabin", cabin, keys, cabin_dist)])
    drive_row = {
        **keys, "drive_date": drive_date, "start_utc": start_utc, "end_utc": end_utc,
        "duration_s": (end_utc - start_utc).total_seconds(), "time_zone": profile.time_zone,
        "source_dir": str(src.folder.resolve()),
        "source_hash": source_hash(fingerprints, profile, list(zones)),
        "profile_file": str(Path(profile.path).resolve()),
        "profile_fingerprint": fingerprints[src.profile_file],
        "log_file": str(src.log_file.resolve()) if src.log_file else None,
        "log_fingerprint": fingerprints[src.log_file] if src.log_file else None,
        **_camera_columns("scene", scene, fingerprints),
        **_camera_columns("cabin", cabin, fingerprints),
        "clock_source": scene.clock_choice.source if scene.clock_choice else None,
        "clock_evidence": scene.clock_choice.evidence if scene.clock_choice else None,
        "clock_confidence": scene.clock_choice.confidence if scene.clock_choice else None,
        "n_waypoints": len(log.waypoints) if log else 0,
        "dist_m": float(np.nanmax(scene_dist)) if not np.isnan(scene_dist).all() else None,
        "problems": problems,
    }
    for name, table in tables.items():
        lake.write_drive(name, table, src.participant_id, drive_date, drive_id)
    lake.write_drive("drives", pa.Table.from_pylist([drive_row]), src.participant_id,
                     drive_date, drive_id)
    return drive_id, problems


def _failed(report: IngestReport, runs: RunLog, source: DriveSource, started: dt.datetime,
            t0: float, line: str, echo: Callable[[str], None]) -> None:
    """Report and record a drive that could not be ingested."""
    report.failed.append(line)
    echo(f"error: {line}")
    runs.add(step="ingest", status="failed", participant_id=source.participant_id,
             code_version=INGEST_VERSION, source=str(source.folder), started_utc=started,
             duration_s=time.perf_counter() - t0, message=line)


def calibrate_unprofiled(src: Path) -> list[str]:
    """For each folder with drive videos but no profile.toml: write the profile `calibrate`
    proposes (and its PNG) and say so; the folder is ingested once its time_zone is filled in."""
    if (src / PROFILE_NAME).exists():
        return []
    if first_video_without_profile(src):  # SRC is one participant's folder
        folders = [src]
    else:
        folders = [p for p in sorted(src.iterdir()) if p.is_dir() and p.name != "truth"
                   and not (p / PROFILE_NAME).exists() and first_video_without_profile(p)]
    lines = []
    for folder in folders:
        video = first_video_without_profile(folder)
        try:
            written, png, _ = write_calibration(video, folder / PROFILE_NAME)
        except (ValueError, VideoError, OSError) as exc:
            lines.append(f"{folder}: no {PROFILE_NAME}, and calibrate could not propose one "
                         f"({exc})")
            continue
        lines.append(f"{folder}: no {PROFILE_NAME}: ran calibrate on {video.name} and wrote "
                     f"{written} (boxes drawn in {png.name}); fill in time_zone, check it, "
                     f"ingest again")
    return lines


def ingest(src: str | Path, lake: Lake, progress: bool = True,
           echo: Callable[[str], None] = print, force: bool = False) -> IngestReport:
    """Ingest every drive under `src` that is new or changed (all with `force`).

    The lake's writer lock is held throughout.
    """
    report = IngestReport()
    drives, notes = discover(src)
    for note in notes:
        echo(f"note: {note}")
    for line in calibrate_unprofiled(Path(src)):
        report.failed.append(line)
        echo(f"error: {line}")
    if not drives and report.failed:
        return report
    if not drives:
        report.failed.append(f"{src}: no drive folders found (see README: input layout)")
        echo(f"error: {report.failed[-1]}")
        return report
    try:
        study_zones = lake_zones(lake.root)
    except ZoneError as exc:  # ingesting anything now could keep a home's positions
        report.failed.append(f"{exc}; nothing ingested")
        echo(f"error: {report.failed[-1]}")
        return report
    zones_read: dict[str, Zones | None] = {}  # participant -> own zones, profiles that loaded
    with lake.writer():
        runs = RunLog(lake)
        current = {} if force else _current_sources(lake)
        for source in tqdm(drives, desc="drives", unit="drive", disable=not progress):
            t0 = time.perf_counter()
            started = dt.datetime.now(dt.UTC)
            fingerprints = file_fingerprints(source)
            try:
                profile = load_profile(source.profile_file)
            except ProfileError as exc:
                _failed(report, runs, source, started, t0, str(exc), echo)
                continue
            try:
                own = profile_zones(profile, source.participant_id)
            except ZoneError as exc:
                _failed(report, runs, source, started, t0, f"{exc}; drive not ingested", echo)
                continue
            zones_read[source.participant_id] = own
            zones = [z for z in (study_zones, own) if z is not None]
            stamp = source_hash(fingerprints, profile, zones)
            known = current.get(str(source.folder.resolve()))
            if known and known[0] == stamp:
                report.current.append(known[1])
                runs.add(step="ingest", status="skipped", participant_id=source.participant_id,
                         drive_id=known[1], code_version=INGEST_VERSION, params=known[0],
                         source=str(source.folder), started_utc=started,
                         duration_s=time.perf_counter() - t0, message="current")
                continue
            try:
                drive_id, problems = ingest_drive(source, lake, progress, fingerprints, profile,
                                                  zones)
            except (DriveError, OSError) as exc:
                _failed(report, runs, source, started, t0, str(exc), echo)
                continue
            report.ingested.append(drive_id)
            report.problems += problems
            for problem in problems:
                echo(f"warning: {problem}")
            runs.add(step="ingest", status="ok", participant_id=source.participant_id,
                     drive_id=drive_id, code_version=INGEST_VERSION, params=stamp,
                     source=str(source.folder), started_utc=started,
                     duration_s=time.perf_counter() - t0, message="; ".join(problems))
        _ingest_participants(Path(src), lake, {d.participant_id for d in drives}, report, echo)
        found = [study_zones] if study_zones else []
        write_zones(lake, found + [z for z in zones_read.values() if z], set(zones_read))
        refresh(lake, echo, runs)
    return report


def _ingest_participants(src: Path, lake: Lake, known: set[str], report: IngestReport,
                         echo: Callable[[str], None]) -> None:
    """SRC's participants file (if any) into the `participants` table; a bad file is one
    error line and leaves the table as it was."""
    try:
        path = participants_file(src)
        notes = import_participants(path, lake, known) if path else []
    except ParticipantsError as exc:
        report.failed.append(str(exc))
        echo(f"error: {exc}")
        return
    for note in notes:
        echo(f"note: {note}")
