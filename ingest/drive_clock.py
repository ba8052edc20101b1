"""The drive clock of a scene video without a burned-in overlay, from the best source there is.

In order (`[clock] source = "auto"`), or the one the profile names:
1. `log`: the drive log's times, the video placed in them by its image motion against the
   logged speed (`ingest.align`); frame-accurate where the speed varies.
2. `creation_time`: the container's tag (taken as UTC, as the MP4 format defines it; it marks
   the start of the recording on most cameras).
3. `file_name`: a local time in the first scene file's name, by `[clock] file_time_pattern`.
4. `start_utc`: an ISO 8601 time in `start_utc.txt` in the drive folder.
A coarse source (2-4) is whole seconds at best and says so in its evidence; where the log
alignment is tried and fails, its evidence is reported beside the source used.
"""

from __future__ import annotations

import datetime as dt
import re
import zoneinfo
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from drivelake.ingest.align import Alignment, Pairing, align_pairings, course_rate, log_speed
from drivelake.ingest.clock import ClockFit
from drivelake.ingest.drivelog import DriveLog
from drivelake.ingest.logformats import parse_time
from drivelake.ingest.motion_signal import MotionSignal
from drivelake.ingest.profile import Profile
from drivelake.ingest.speed import SpeedTrack, integrate_distance

START_UTC_FILE: Final = "start_utc.txt"
_STRPTIME_RE: Final = {"%Y": r"\d{4}", "%y": r"\d{2}", "%m": r"\d{2}", "%d": r"\d{2}",
                       "%H": r"\d{2}", "%I": r"\d{2}", "%M": r"\d{2}", "%S": r"\d{2}",
                       "%f": r"\d{1,6}", "%j": r"\d{3}", "%b": r"[A-Za-z]{3}",
                       "%p": r"(?:AM|PM|am|pm)", "%%": "%"}


class ClockSourceError(ValueError):
    """No usable clock source; the message names the file and what to add."""


@dataclass(frozen=True)
class ClockChoice:
    source: str  # overlay | log | creation_time | file_name | start_utc
    evidence: str
    confidence: float | None  # the alignment's r for `log`; NULL where nothing measures it


def pattern_regex(pattern: str) -> re.Pattern[str]:
    """A regex that finds text a strptime `pattern` could parse."""
    parts = re.split(r"(%.)", pattern)
    return re.compile("".join(_STRPTIME_RE.get(p, re.escape(p)) if p.startswith("%") and len(p) == 2
                              else re.escape(p) for p in parts if p))


def file_name_time(path: Path, pattern: str) -> dt.datetime | None:
    """The naive local time `pattern` finds in `path`'s name, or None."""
    match = pattern_regex(pattern).search(path.name)
    if not match:
        return None
    try:
        return dt.datetime.strptime(match.group(0), pattern)
    except ValueError:
        return None


def local_to_utc(value: dt.datetime, time_zone: str) -> dt.datetime:
    return value.replace(tzinfo=zoneinfo.ZoneInfo(time_zone)).astimezone(dt.UTC)


def utc_to_local_s(utc_s: np.ndarray, time_zone: str) -> np.ndarray:
    """Unix seconds -> seconds since 1970-01-01 in local wall time (offset per distinct hour)."""
    zone = zoneinfo.ZoneInfo(time_zone)
    out = np.full_like(utc_s, np.nan)
    ok = np.isfinite(utc_s)
    hours = np.floor(utc_s[ok] / 3600.0)
    offsets = {h: dt.datetime.fromtimestamp(h * 3600.0, zone).utcoffset().total_seconds()
               for h in np.unique(hours)}
    out[ok] = utc_s[ok] + np.array([offsets[h] for h in hours])
    return out


def _start_utc_file(folder: Path) -> dt.datetime | None:
    path = folder / START_UTC_FILE
    if not path.exists():
        return None
    try:
        return parse_time(path.read_text().strip())
    except (ValueError, OSError) as exc:
        raise ClockSourceError(f"{path}: {exc}; write one ISO 8601 time such as "
                               f"2026-05-04T12:00:00Z") from None


def _usable_fixes(log: DriveLog) -> tuple[np.ndarray, ...]:
    """(times in Unix s, lat, lon, logged speed, logged course; NaN where not logged) of the
    log's usable fixes."""
    usable = [w for w in log.waypoints if w.usable]
    return (np.array([w.ts_utc.timestamp() for w in usable]),
            np.array([w.lat_deg for w in usable]), np.array([w.lon_deg for w in usable]),
            np.array([np.nan if w.log_speed_mps is None else w.log_speed_mps for w in usable]),
            np.array([np.nan if w.log_course_deg is None else w.log_course_deg for w in usable]))


def log_arrays(log: DriveLog) -> tuple[np.ndarray, np.ndarray, str]:
    """(times in Unix s, speeds, source) of the usable fixes: logged or from positions."""
    t, lat, lon, speed, _ = _usable_fixes(log)
    return log_speed(t, lat, lon, speed)


def log_turn_arrays(log: DriveLog) -> tuple[np.ndarray, np.ndarray] | None:
    """(times in Unix s, heading rates in deg/s) from the log's course over ground
    (`align.course_rate`), at each fix's logged speed or else the speed from its positions;
    None where the log has no course (a rate from noisy positions only hurts the placement)."""
    t, lat, lon, speed, course = _usable_fixes(log)
    if not np.isfinite(course).any():
        return None
    speed_t, speed_v, _ = log_speed(t, lat, lon, speed)
    if not len(speed_t):
        return None
    at_fix = np.where(np.isfinite(speed), speed, np.interp(t, speed_t, speed_v))
    return course_rate(t, course, at_fix)


def _creation_start(creation_time: str, video: Path,
                    problems: list[str]) -> dt.datetime | None:
    """The container's creation_time as a start, or None with the reason in `problems` (a tag
    that is not a time, or an epoch such as 1904 written by a camera whose clock was unset)."""
    try:
        return parse_time(creation_time)
    except ValueError as exc:
        problems.append(f"{video}: container creation_time {creation_time!r} not used ({exc})")
        return None


def coarse_start(profile: Profile, files: list[Path], folder: Path, creation_time: str | None,
                  problems: list[str]) -> tuple[str, dt.datetime, str] | None:
    """(source, start UTC, evidence) of the first coarse source the drive has; sources found
    but unusable are reported in `problems`."""
    wanted = profile.clock.source
    if wanted in ("auto", "creation_time") and creation_time:
        start = _creation_start(creation_time, files[0], problems)
        if start is not None:
            return ("creation_time", start,
                    f"{files[0]}: container creation_time {creation_time} (whole seconds)")
    pattern = profile.clock.file_time_pattern
    if wanted in ("auto", "file_name") and pattern:
        local = file_name_time(files[0], pattern)
        if local is not None:
            return ("file_name", local_to_utc(local, profile.time_zone),
                    f"{files[0].name} read with {pattern!r} as {profile.time_zone} time")
    if wanted in ("auto", "start_utc"):
        start = _start_utc_file(folder)
        if start is not None:
            return "start_utc", start, f"{folder / START_UTC_FILE}"
    return None


def _what_to_add(profile: Profile, folder: Path) -> str:
    wanted = profile.clock.source
    hints = {"log": "a drive log whose speed varies while the video runs",
             "creation_time": "a container creation_time tag",
             "file_name": f"a scene file name matching {profile.clock.file_time_pattern!r}",
             "start_utc": f"{folder / START_UTC_FILE} with the start time"}
    if wanted != "auto":
        return hints[wanted]
    return ("one of: [scene.overlay] boxes (run `drivelake overlay detect`), a drive log whose "
            "speed varies, a container creation_time, [clock] file_time_pattern, or "
            f"{folder / START_UTC_FILE}")


def image_sequence_clock(files: list[Path], profile: Profile) -> tuple[ClockFit, ClockChoice]:
    """Each still's capture time from its file name (`[clock] file_time_pattern`, local time);
    a name it does not fit leaves that frame unfitted (`unreadable`)."""
    pattern = profile.clock.file_time_pattern
    if pattern is None:
        raise ClockSourceError(f"{files[0].parent}: an image sequence needs [clock] "
                               f"file_time_pattern, the capture time in each file name "
                               f"(e.g. '%y%m%d_%H%M%S%f' for {files[0].name})")
    times = [file_name_time(f, pattern) for f in files]
    utc_s = np.array([np.nan if t is None else local_to_utc(t, profile.time_zone).timestamp()
                      for t in times])
    if np.isnan(utc_s).all():
        raise ClockSourceError(f"{files[0]}: no file name of the image sequence fits "
                               f"[clock] file_time_pattern {pattern!r}")
    clock = _fit(utc_s, profile.time_zone, "file_name")
    clock.time_flag = ["file_name" if np.isfinite(u) else "unreadable" for u in utc_s]
    n_read = int(np.isfinite(utc_s).sum())
    return clock, ClockChoice("file_name", f"capture time of {n_read}/{len(files)} stills from "
                                           f"their names ({pattern!r}, {profile.time_zone})", None)


def alignments(motion: MotionSignal, log_t_s: np.ndarray, log_speed_mps: np.ndarray,
               turn: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, Alignment | None]:
    """The video placed in the log by each image motion measure of speed against the logged
    speed, and, given the heading rate of the log's course (`turn`: times, deg/s), by each of
    them together with the turn measure against it (named e.g. 'ground + turn')."""
    t_s = motion.times_s()
    speed = {m: Pairing(t_s, motion.values(m), log_t_s, log_speed_mps)
             for m in motion.measures if m != "turn"}
    found = {m: align_pairings([p]) for m, p in speed.items()}
    if turn is not None and "turn" in motion.measures:
        heading = Pairing(t_s, motion.values("turn"), *turn)
        found |= {f"{m} + turn": align_pairings([p, heading], "log speed and course")
                  for m, p in speed.items()}
    return found


def best_alignment(found: dict[str, Alignment | None]) -> tuple[Alignment | None, str]:
    """Of `alignments`, the confident one whose motion follows the logged speed best (highest
    peak r), else the best of the rest; with the measure's name."""
    placed = [(a, measure) for measure, a in found.items() if a is not None]
    if not placed:
        return None, ""
    return max(placed, key=lambda am: (am[0].ok, am[0].peak_r))


def clock_without_overlay(pts_s: np.ndarray, motion: MotionSignal, log: DriveLog | None,
                          profile: Profile, files: list[Path], folder: Path,
                          creation_time: str | None) -> tuple[ClockFit, ClockChoice, list[str]]:
    """The fitted clock of a scene video without overlay, the source used and any caveats."""
    problems: list[str] = []
    alignment: Alignment | None = None
    if log is not None and profile.clock.source in ("auto", "log"):
        t, v, _ = log_arrays(log)
        alignment, measure = best_alignment(alignments(motion, t, v, log_turn_arrays(log)))
        evidence = (f"{alignment.evidence()} (image motion: {measure})" if alignment
                    else "the log and the video cannot overlap")
        if alignment is not None and (alignment.ok or profile.clock.source == "log"):
            if not alignment.ok:
                problems.append(f"{log.path}: low-confidence alignment to the video used, as "
                                f"[clock] source = 'log' asks ({evidence})")
            utc_s = pts_s + alignment.offset_s
            return (_fit(utc_s, profile.time_zone, "log_aligned"),
                    ClockChoice("log", evidence, round(alignment.peak_r, 4)), problems)
        reason = evidence
        problems.append(f"{log.path}: the video could not be placed in the log by its speed "
                        f"({reason})")
    coarse = coarse_start(profile, files, folder, creation_time, problems)
    if coarse is None:
        tried = f" ({problems[-1]})" if problems else ""
        raise ClockSourceError(f"{files[0]}: no drive clock: the scene has no overlay and "
                               f"no clock source was found{tried}; "
                               f"add {_what_to_add(profile, folder)}")
    source, start, evidence = coarse
    utc_s = pts_s - pts_s[0] + start.timestamp()
    return _fit(utc_s, profile.time_zone, source), ClockChoice(source, evidence, None), problems


def _fit(utc_s: np.ndarray, time_zone: str, flag: str) -> ClockFit:
    return ClockFit(utc_to_local_s(utc_s, time_zone), utc_s, [flag] * len(utc_s), 0, 0, 0)


def log_speed_track(utc_s: np.ndarray, log: DriveLog | None) -> SpeedTrack:
    """Speed and odometer from the log where the video has no overlay speed: the logged speed
    (or the speed between fixes) at each frame's time; NaN, flag `no_log`, outside the log."""
    n = len(utc_s)
    shown = np.full(n, np.nan)
    if log is None or not any(w.usable for w in log.waypoints):
        return SpeedTrack(shown, np.full(n, np.nan), ["no_log"] * n, np.full(n, np.nan))
    t, v, source = log_arrays(log)
    inside = np.isfinite(utc_s) & (utc_s >= t[0]) & (utc_s <= t[-1])
    speed = np.where(inside, np.interp(utc_s, t, v), np.nan)
    flag = "log" if source == "log speed" else "gps_positions"
    flags = [flag if ok else "no_log" for ok in inside]
    dist = integrate_distance(np.where(inside, utc_s, np.nan), t, v)
    return SpeedTrack(shown, speed, flags, dist)
