"""The telematics drive log: GPS waypoints (~0.5-10 Hz) from CSV, NMEA or GPX.

The formats and header names accepted are in `ingest.logformats`. Every line that does not
parse is reported with its reason, never guessed.

Repairs are flagged, not hidden: re-sorted out-of-order points (`out_of_order`), repeated
time stamps (`duplicate`, unusable) and points implying an impossible speed (`jump`, unusable).
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from pyproj import Geod

from drivelake.ingest.logformats import LogFormatError, Rejected, read_points

WGS84_GEOD: Final = Geod(ellps="WGS84")
LOG_SUFFIXES: Final = (".csv", ".tsv", ".gpx", ".nmea")
SHOWN_REJECTS: Final = 3


class DriveLogError(ValueError):
    """A drive log that yields no usable waypoints; the message names the file."""


@dataclass
class Waypoint:
    seq: int
    ts_utc: dt.datetime
    lat_deg: float
    lon_deg: float
    log_speed_mps: float | None = None
    flag: str = "ok"
    usable: bool = True
    log_course_deg: float | None = None  # course over ground as logged, clockwise from north


@dataclass
class DriveLog:
    path: str
    waypoints: list[Waypoint]
    rejected: list[Rejected] = field(default_factory=list)
    log_format: str = "csv"

    def rejected_summary(self) -> str:
        """'2 line(s) rejected: line 3 (reason); line 4 (reason)', the first few shown."""
        what = "point" if self.log_format == "gpx" else "line"
        shown = "; ".join(f"{what} {n} ({why})" for n, why in self.rejected[:SHOWN_REJECTS])
        more = (f"; +{len(self.rejected) - SHOWN_REJECTS} more"
                if len(self.rejected) > SHOWN_REJECTS else "")
        return f"{len(self.rejected)} {what}(s) rejected: {shown}{more}"

    def problems(self) -> list[str]:
        out = []
        if self.rejected:
            out.append(f"{self.path}: {self.rejected_summary()}")
        for flag in ("out_of_order", "duplicate", "jump"):
            n = sum(w.flag == flag for w in self.waypoints)
            if n:
                out.append(f"{self.path}: {n} waypoint(s) flagged {flag}")
        return out


def distance_m(lat1, lon1, lat2, lon2):
    """Geodesic distance on the WGS 84 ellipsoid (pyproj); scalars or numpy arrays of
    degrees."""
    return WGS84_GEOD.inv(lon1, lat1, lon2, lat2)[2]


def _flag(waypoints: list[Waypoint], max_speed_mps: float) -> list[Waypoint]:
    """Flag repairs in place; return the waypoints in time order (log order kept in `seq`)."""
    latest: dt.datetime | None = None
    for w in waypoints:
        if latest is not None and w.ts_utc < latest:
            w.flag = "out_of_order"
        latest = w.ts_utc if latest is None else max(latest, w.ts_utc)
    ordered = sorted(waypoints, key=lambda w: (w.ts_utc, w.seq))
    last: Waypoint | None = None
    for i, w in enumerate(ordered):
        if last is not None and w.ts_utc == last.ts_utc:
            w.flag, w.usable = "duplicate", False
            continue
        if last is not None:
            dt_s = (w.ts_utc - last.ts_utc).total_seconds()
            if distance_m(last.lat_deg, last.lon_deg, w.lat_deg, w.lon_deg) / dt_s > max_speed_mps:
                nxt = ordered[i + 1] if i + 1 < len(ordered) else None
                # a lone spike: the next point agrees with the last good one, not with this one
                back = nxt is not None and nxt.ts_utc > last.ts_utc and distance_m(
                    last.lat_deg, last.lon_deg, nxt.lat_deg, nxt.lon_deg) / (
                    nxt.ts_utc - last.ts_utc).total_seconds() <= max_speed_mps
                if back or nxt is None:
                    w.flag, w.usable = "jump", False
                    continue
        last = w
    return ordered


def read_drive_log(path: str | Path, max_speed_mps: float = 70.0) -> DriveLog:
    """Waypoints of one drive log, flagged and in time order."""
    path = Path(path)
    if not path.exists():
        raise DriveLogError(f"{path}: file not found")
    if path.stat().st_size == 0:
        raise DriveLogError(f"{path}: empty file (0 bytes)")
    try:
        points, rejected, log_format = read_points(path)
    except (LogFormatError, OSError) as exc:
        raise DriveLogError(f"{path}: {exc}") from None
    log = DriveLog(str(path), [], rejected, log_format)
    if not points:
        raise DriveLogError(f"{path}: no parseable waypoints ({log.rejected_summary()})")
    log.waypoints = _flag([Waypoint(i, p.ts_utc, p.lat_deg, p.lon_deg, p.speed_mps,
                                    log_course_deg=p.course_deg)
                           for i, p in enumerate(points)], max_speed_mps)
    return log
