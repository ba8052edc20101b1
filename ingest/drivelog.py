"""The telematics drive log: GPS waypoints (~0.5 Hz) from CSV or GPX.

CSV: a header row naming a time column (`ts_utc`, `timestamp`, `time`, `datetime`, `utc`),
latitude (`lat`, `latitude`, `lat_deg`) and longitude (`lon`, `lng`, `longitude`, `lon_deg`),
optionally speed (`speed_mps`, `speed_kmh`, `speed_mph`). Times are ISO 8601 (a zone suffix,
else UTC) or Unix seconds. Lines that do not parse are counted and reported, never guessed.

Repairs are flagged, not hidden: re-sorted out-of-order points (`out_of_order`), repeated
time stamps (`duplicate`, unusable) and points implying an impossible speed (`jump`, unusable).
"""

from __future__ import annotations

import csv
import datetime as dt
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

EARTH_RADIUS_M: Final = 6_371_008.8
LOG_SUFFIXES: Final = (".csv", ".gpx")
_TIME_COLS: Final = ("ts_utc", "timestamp", "time", "datetime", "utc", "gps_time")
_LAT_COLS: Final = ("lat", "latitude", "lat_deg")
_LON_COLS: Final = ("lon", "lng", "longitude", "lon_deg", "long")
_SPEED_COLS: Final = {"speed_mps": 1.0, "speed_kmh": 1 / 3.6, "speed_kph": 1 / 3.6,
                      "speed_mph": 0.44704}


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


@dataclass
class DriveLog:
    path: str
    waypoints: list[Waypoint]
    bad_lines: list[int] = field(default_factory=list)

    def problems(self) -> list[str]:
        out = []
        if self.bad_lines:
            shown = ", ".join(str(n) for n in self.bad_lines[:5])
            more = f" (+{len(self.bad_lines) - 5} more)" if len(self.bad_lines) > 5 else ""
            out.append(f"{self.path}: {len(self.bad_lines)} unparseable line(s): {shown}{more}")
        for flag in ("out_of_order", "duplicate", "jump"):
            n = sum(w.flag == flag for w in self.waypoints)
            if n:
                out.append(f"{self.path}: {n} waypoint(s) flagged {flag}")
        return out


def haversine_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(min(1.0, h)))


def parse_time(text: str) -> dt.datetime:
    """ISO 8601 (naive means UTC) or Unix seconds -> aware UTC datetime."""
    text = text.strip()
    try:
        return dt.datetime.fromtimestamp(float(text), dt.UTC)
    except ValueError:
        pass
    value = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    return value.replace(tzinfo=dt.UTC) if value.tzinfo is None else value.astimezone(dt.UTC)


def _column(header: list[str], names: tuple[str, ...] | list[str]) -> int | None:
    lowered = [h.strip().lower() for h in header]
    for name in names:
        if name in lowered:
            return lowered.index(name)
    return None


def _read_csv(path: Path) -> tuple[list[Waypoint], list[int]]:
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise DriveLogError(f"{path}: empty drive log")
    header = rows[0]
    t_col, lat_col, lon_col = (_column(header, c) for c in (_TIME_COLS, _LAT_COLS, _LON_COLS))
    if t_col is None or lat_col is None or lon_col is None:
        raise DriveLogError(f"{path}: header {header!r} lacks a time, lat or lon column")
    speed_col = _column(header, list(_SPEED_COLS))
    speed_scale = _SPEED_COLS[header[speed_col].strip().lower()] if speed_col is not None else 1.0
    waypoints, bad = [], []
    for line_no, row in enumerate(rows[1:], start=2):
        try:
            lat, lon = float(row[lat_col]), float(row[lon_col])
            if not (-90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
                raise ValueError("position out of range")
            speed = None
            if speed_col is not None and row[speed_col].strip():
                speed = float(row[speed_col]) * speed_scale
            waypoints.append(Waypoint(len(waypoints), parse_time(row[t_col]), lat, lon, speed))
        except (ValueError, IndexError, OverflowError):
            if any(cell.strip() for cell in row):
                bad.append(line_no)
    return waypoints, bad


def _read_gpx(path: Path) -> tuple[list[Waypoint], list[int]]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise DriveLogError(f"{path}: not valid GPX ({exc})") from None
    waypoints, bad = [], []
    points = [el for el in root.iter() if el.tag.rsplit("}", 1)[-1] in ("trkpt", "rtept")]
    for n, point in enumerate(points, start=1):
        time_el = next((c for c in point if c.tag.rsplit("}", 1)[-1] == "time"), None)
        try:
            ts = parse_time(time_el.text or "") if time_el is not None else None
            if ts is None:
                raise ValueError("no time")
            waypoints.append(Waypoint(len(waypoints), ts, float(point.get("lat", "")),
                                      float(point.get("lon", ""))))
        except ValueError:
            bad.append(n)
    return waypoints, bad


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
            if haversine_m(last.lat_deg, last.lon_deg, w.lat_deg, w.lon_deg) / dt_s > max_speed_mps:
                nxt = ordered[i + 1] if i + 1 < len(ordered) else None
                # a lone spike: the next point agrees with the last good one, not with this one
                back = nxt is not None and nxt.ts_utc > last.ts_utc and haversine_m(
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
    reader = _read_gpx if path.suffix.lower() == ".gpx" else _read_csv
    waypoints, bad = reader(path)
    if not waypoints:
        raise DriveLogError(f"{path}: no parseable waypoints ({len(bad)} bad line(s))")
    return DriveLog(str(path), _flag(waypoints, max_speed_mps), bad)
