"""Read the raw points of a drive log in any of the formats loggers write: CSV, NMEA, GPX.

Each reader returns the points it could read and, for every line (or GPX point) it could not,
the line number and the reason, so a user can fix the file instead of guessing. Formats are
told apart by content, not by suffix: a `$` sentence is NMEA, a `<` document is GPX, anything
else is delimited text.

CSV: the header row is the first of the opening lines that names a time, a latitude and a
longitude column; lines above it (a logger's preamble such as `RawGPS`) are skipped. Names
are matched case-blind with units in brackets or as a suffix (`Speed (km/h)`, `speed_kmh`,
`Time (UTC)`, `GPS Time`, `Lat`/`Long`). Times are ISO 8601 (a zone suffix, else UTC), Unix
seconds or Unix milliseconds; a separate date column is joined to a time-of-day column. A
course over ground (degrees clockwise from north, as receivers derive it from Doppler) is read
where the log has one: a CSV `course`/`heading`/`bearing` column, RMC's track angle, GPX 1.0's
`<course>`; an empty or unreadable course is None, never a rejected line.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Final

HEADER_SEARCH_LINES: Final = 50
TIME_NAMES: Final = ("ts_utc", "timestamp", "time", "datetime", "date_time", "utc", "gps_time",
                     "time_utc", "utc_time", "gps_timestamp", "unix_time", "epoch", "time_ms",
                     "timestamp_ms", "unix_ms", "epoch_ms")
DATE_NAMES: Final = ("date", "gps_date", "utc_date", "date_utc")
LAT_NAMES: Final = ("lat", "latitude", "lat_deg", "gps_lat", "gps_latitude", "latitude_deg")
LON_NAMES: Final = ("lon", "lng", "long", "longitude", "lon_deg", "gps_lon", "gps_long",
                    "gps_lng", "gps_longitude", "longitude_deg")
SPEED_NAMES: Final = ("speed", "gps_speed", "velocity", "ground_speed", "speed_over_ground",
                      "sog")
SPEED_UNITS_MPS: Final = {"m/s": 1.0, "mps": 1.0, "ms": 1.0, "km/h": 1 / 3.6, "kmh": 1 / 3.6,
                          "kph": 1 / 3.6, "mph": 0.44704, "kn": 0.514444, "knots": 0.514444,
                          "kt": 0.514444, "kts": 0.514444}
COURSE_NAMES: Final = ("course", "heading", "bearing", "course_over_ground", "cog",
                       "true_course", "track_angle", "gps_course", "gps_heading", "gps_bearing",
                       "course_deg", "heading_deg", "bearing_deg")
COURSE_UNITS: Final = (None, "deg", "degree", "degrees", "°")
KNOT_MPS: Final = 0.514444
_UNIT_SUFFIX_RE: Final = re.compile(r"^(?P<name>.+?)_(?P<unit>mps|ms|kmh|kph|mph|kn|knots|kts)$")
_BRACKET_RE: Final = re.compile(r"[(\[]([^)\]]*)[)\]]")
_NMEA_RMC_RE: Final = re.compile(r"^\$(?:GP|GN|GL|GA|BD|GB)RMC,")
EARLIEST_UTC: Final = dt.datetime(1990, 1, 1, tzinfo=dt.UTC)  # before this: not a clock time
LATEST_UTC: Final = dt.datetime(2100, 1, 1, tzinfo=dt.UTC)


class LogFormatError(ValueError):
    """The file as a whole cannot be read as a drive log (the message says why)."""


@dataclass(frozen=True)
class RawPoint:
    line_no: int
    ts_utc: dt.datetime
    lat_deg: float
    lon_deg: float
    speed_mps: float | None
    course_deg: float | None = None  # clockwise from north, 0-360


Rejected = tuple[int, str]  # (line number, reason)


def parse_time(text: str, unit: str | None = None) -> dt.datetime:
    """ISO 8601 (naive means UTC), Unix seconds or Unix milliseconds -> aware UTC datetime.

    Raises ValueError with the reason, also for numbers that are no absolute time (seconds
    since the logger started).
    """
    text = text.strip()
    try:
        number = float(text)
    except ValueError:
        number = None
    if number is not None:
        millis = unit == "ms" or (unit is None and abs(number) >= 1e11)
        value = dt.datetime.fromtimestamp(number / 1000.0 if millis else number, dt.UTC)
    else:
        iso = re.sub(r"^(\d{4})/(\d{1,2})/(\d{1,2})", r"\1-\2-\3", text).replace("Z", "+00:00")
        iso = re.sub(r"^(\d{4})-(\d)(?=-)", r"\1-0\2", iso)
        iso = re.sub(r"^(\d{4}-\d{2})-(\d)(?=\D|$)", r"\1-0\2", iso)
        try:
            value = dt.datetime.fromisoformat(iso)
        except ValueError:
            raise ValueError(
                f"time {text!r} is not ISO 8601, Unix seconds or milliseconds") from None
        value = value.replace(tzinfo=dt.UTC) if value.tzinfo is None else value.astimezone(dt.UTC)
    if not EARLIEST_UTC <= value < LATEST_UTC:
        raise ValueError(f"time {text!r} reads as {value:%Y-%m-%d}, not a clock time "
                         f"(seconds since the logger started?)")
    return value


def _number(text: str, decimal_comma: bool) -> float:
    text = text.strip()
    return float(text.replace(",", ".") if decimal_comma else text)


def _position(lat: float, lon: float) -> tuple[float, float]:
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"position {lat}, {lon} out of range")
    if lat == 0 and lon == 0:
        raise ValueError("position 0, 0 (no fix)")
    return lat, lon


def header_key(cell: str) -> tuple[str, str | None]:
    """A header cell as (snake_case name, unit or None): 'Speed (km/h)' -> ('speed', 'km/h')."""
    text = cell.strip().lstrip("\ufeff").lower()
    unit = None
    if match := _BRACKET_RE.search(text):
        unit = match.group(1).strip() or None
        text = text[: match.start()] + text[match.end():]
    name = re.sub(r"[^a-z0-9]+", "_", text).strip("_")
    if unit is None and (match := _UNIT_SUFFIX_RE.match(name)):
        name, unit = match.group("name"), match.group("unit")
    return name, unit


@dataclass(frozen=True)
class _Columns:
    time: int
    time_unit: str | None
    lat: int
    lon: int
    date: int | None
    speed: int | None
    speed_scale: float
    course: int | None


def _find(keys: list[tuple[str, str | None]], names: tuple[str, ...]) -> int | None:
    for wanted in names:
        for i, (name, _) in enumerate(keys):
            if name == wanted:
                return i
    return None


def _columns(row: list[str]) -> _Columns | None:
    keys = [header_key(c) for c in row]
    t, lat, lon = _find(keys, TIME_NAMES), _find(keys, LAT_NAMES), _find(keys, LON_NAMES)
    if t is None or lat is None or lon is None:
        return None
    speed = _find(keys, SPEED_NAMES)
    scale = 1.0
    if speed is not None:
        unit = (keys[speed][1] or "m/s").replace(" ", "")
        if unit not in SPEED_UNITS_MPS:
            raise LogFormatError(f"speed column {row[speed]!r} has unit {unit!r}; "
                                 f"accepted units: {', '.join(SPEED_UNITS_MPS)}")
        scale = SPEED_UNITS_MPS[unit]
    time_unit = keys[t][1] if keys[t][1] in ("s", "ms") else None
    if time_unit is None and keys[t][0].endswith("_ms"):
        time_unit = "ms"
    date = _find(keys, DATE_NAMES)
    course = _find(keys, COURSE_NAMES)
    if course is not None and keys[course][1] not in COURSE_UNITS:
        raise LogFormatError(f"course column {row[course]!r} has unit {keys[course][1]!r}; "
                             f"a course is read in degrees clockwise from north")
    return _Columns(t, time_unit, lat, lon, date if date != t else None, speed, scale, course)


def _delimiter(lines: list[str]) -> str:
    counts = {d: sum(line.count(d) for line in lines) for d in (",", ";", "\t", "|")}
    return max(counts, key=counts.get)


def accepted_names() -> str:
    return (f"time: {', '.join(TIME_NAMES)}; latitude: {', '.join(LAT_NAMES)}; "
            f"longitude: {', '.join(LON_NAMES)}; optional speed: {', '.join(SPEED_NAMES)} "
            f"with a unit in brackets or as a suffix; optional course (degrees): "
            f"{', '.join(COURSE_NAMES)}")


def read_csv(text: str) -> tuple[list[RawPoint], list[Rejected]]:
    lines = text.splitlines()
    delimiter = _delimiter(lines[:HEADER_SEARCH_LINES])
    rows = list(csv.reader(io.StringIO(text), delimiter=delimiter))
    for header_at, row in enumerate(rows[:HEADER_SEARCH_LINES]):
        cols = _columns(row)
        if cols is not None:
            break
    else:
        first = next((r for r in rows if any(c.strip() for c in r)), [])
        raise LogFormatError(f"no header row with a time, latitude and longitude column in the "
                             f"first {HEADER_SEARCH_LINES} lines (first row {first!r}; accepted "
                             f"names, any case, units in brackets: {accepted_names()})")
    decimal_comma = delimiter != ","
    points, rejected = [], []
    for line_no, row in enumerate(rows[header_at + 1:], start=header_at + 2):
        if not any(cell.strip() for cell in row):
            continue
        try:
            if len(row) <= max(cols.time, cols.lat, cols.lon):
                raise ValueError(f"{len(row)} field(s), the header has {len(rows[header_at])}")
            stamp = row[cols.time]
            if cols.date is not None and not re.search(r"\d{4}", stamp):
                stamp = f"{row[cols.date].strip()}T{stamp.strip()}"
            ts = parse_time(stamp, cols.time_unit)
            lat, lon = _position(_number(row[cols.lat], decimal_comma),
                                 _number(row[cols.lon], decimal_comma))
            speed = None
            if cols.speed is not None and cols.speed < len(row) and row[cols.speed].strip():
                speed = _number(row[cols.speed], decimal_comma) * cols.speed_scale
            course = (_course(row[cols.course], decimal_comma)
                      if cols.course is not None and cols.course < len(row) else None)
            points.append(RawPoint(line_no, ts, lat, lon, speed, course))
        except (ValueError, OverflowError) as exc:
            rejected.append((line_no, str(exc)))
    return points, rejected


def _course(text: str, decimal_comma: bool = False) -> float | None:
    """A course in degrees folded into 0-360, or None where the field is empty or no number."""
    try:
        value = _number(text, decimal_comma)
    except ValueError:
        return None
    return value % 360.0 if math.isfinite(value) else None


def _nmea_checksum_ok(sentence: str) -> bool:
    body, star, given = sentence[1:].partition("*")
    if not star:
        return True  # some loggers omit it
    value = 0
    for char in body:
        value ^= ord(char)
    return f"{value:02X}" == given.strip()[:2].upper()


def _nmea_angle(value: str, hemisphere: str, degree_digits: int) -> float:
    degrees = float(value[:degree_digits]) + float(value[degree_digits:]) / 60.0
    return -degrees if hemisphere.upper() in ("S", "W") else degrees


def _rmc(sentence: str) -> tuple[dt.datetime, float, float, float | None, float | None]:
    if not _nmea_checksum_ok(sentence):
        raise ValueError("NMEA checksum mismatch")
    f = sentence.split("*")[0].split(",")
    if len(f) < 10:
        raise ValueError(f"RMC sentence with {len(f)} fields, expected at least 10")
    if f[2] != "A":
        raise ValueError(f"RMC status {f[2] or 'empty'!r}: no valid fix")
    clock, date = f[1], f[9]
    ts = dt.datetime.strptime(date + clock.split(".")[0], "%d%m%y%H%M%S").replace(tzinfo=dt.UTC)
    if "." in clock:
        ts += dt.timedelta(seconds=float("0." + clock.split(".")[1]))
    lat = _nmea_angle(f[3], f[4], 2)
    lon = _nmea_angle(f[5], f[6], 3)
    speed = float(f[7]) * KNOT_MPS if f[7] else None
    return ts, lat, lon, speed, _course(f[8])


def read_nmea(text: str) -> tuple[list[RawPoint], list[Rejected]]:
    """Fixes from RMC sentences (time, date, position, speed); other sentences are skipped."""
    points, rejected, n_rmc = [], [], 0
    for line_no, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not _NMEA_RMC_RE.match(line):
            if line and not line.startswith("$"):
                rejected.append((line_no, "not an NMEA sentence"))
            continue
        n_rmc += 1
        try:
            ts, lat, lon, speed, course = _rmc(line)
            lat, lon = _position(lat, lon)
            points.append(RawPoint(line_no, ts, lat, lon, speed, course))
        except (ValueError, IndexError) as exc:
            rejected.append((line_no, str(exc)))
    if not n_rmc:
        raise LogFormatError("NMEA file without RMC sentences ($GPRMC/$GNRMC carry the date, "
                             "time, position and speed a drive log needs)")
    return points, rejected


def _child(element: ET.Element, name: str) -> ET.Element | None:
    return next((c for c in element.iter() if c.tag.rsplit("}", 1)[-1] == name), None)


def read_gpx(text: str) -> tuple[list[RawPoint], list[Rejected]]:
    """Track and route points; `speed` (m/s) and `course` (degrees; GPX 1.0 or an extension)
    where present."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise LogFormatError(f"not valid GPX ({exc})") from None
    points, rejected = [], []
    tagged = [el for el in root.iter() if el.tag.rsplit("}", 1)[-1] in ("trkpt", "rtept")]
    for n, point in enumerate(tagged, start=1):
        try:
            time_el = _child(point, "time")
            if time_el is None or not (time_el.text or "").strip():
                raise ValueError("point without <time>")
            lat, lon = _position(float(point.get("lat", "nan")), float(point.get("lon", "nan")))
            speed_el = _child(point, "speed")
            speed = float(speed_el.text) if speed_el is not None and speed_el.text else None
            course_el = _child(point, "course")
            course = _course(course_el.text or "") if course_el is not None else None
            points.append(RawPoint(n, parse_time(time_el.text), lat, lon, speed, course))
        except ValueError as exc:
            rejected.append((n, str(exc)))
    return points, rejected


def read_points(path: Path) -> tuple[list[RawPoint], list[Rejected], str]:
    """Points, rejected lines and the format name ('csv', 'nmea' or 'gpx') of one log file."""
    text = path.read_text(encoding="utf-8", errors="replace").lstrip("\ufeff")
    head = text.lstrip()[:1]
    if head == "$":
        return (*read_nmea(text), "nmea")
    if head == "<":
        return (*read_gpx(text), "gpx")
    return (*read_csv(text), "csv")
