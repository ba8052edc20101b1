"""Turn overlay OCR text into a wall-clock time and a speed.

Dashcams differ in date order (Y-M-D, D/M/Y, M/D/Y, month names; Thai Buddhist-era years),
12/24 h clocks, speed units
(km/h, mph, m/s), decimal commas and placeholder dashes; these parsers accept all of them and
say why when they cannot.
"""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass
from typing import Final

DATE_ORDERS: Final = ("YMD", "DMY", "MDY")
BUDDHIST_ERA_OFFSET: Final = 543
BUDDHIST_ERA_YEARS: Final = (2500, 2700)  # no camera shows a Gregorian year this far ahead
CAMERA_YEARS: Final = (1990, 2100)  # a date outside these years is a misreading
SPEED_UNITS_MPS: Final[dict[str, float]] = {"km/h": 1000.0 / 3600.0, "mph": 1609.344 / 3600.0,
                                             "m/s": 1.0}
_MONTHS: Final = {m: i + 1 for i, m in enumerate(
    ["JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT", "NOV", "DEC"])}

# a space may split two digits: seven-segment '1's stand at the right of their cell
_TIME_RE = re.compile(r"(?<![\d:])(?<!:\s)(\d\s?\d|\d)\s?[:.]\s?(\d\s?\d)\s?[:.]\s?(\d\s?\d)(?!\d)"
                      r"(?:\s*([AP])\.?M\b)?")
_YMD_RE = re.compile(r"(?<!\d)(\d{4})\s?[-/.]\s?(\d{1,2})\s?[-/.]\s?(\d{1,2})(?!\d)")
_XXY_RE = re.compile(r"(?<!\d)(\d{1,2})\s?[-/.]\s?(\d{1,2})\s?[-/.]\s?(\d{4}|\d{2})(?![\d:])")
_NAMED_RE = re.compile(r"(?<!\d)(\d{1,2})\s?[-/ ]?\s?([A-Z]{3})[A-Z]*\s?[-/ ,]?\s?(\d{4})(?!\d)")
UNIT_RE = re.compile(r"(KM\s?/?\s?H|KPH|MPH|M\s?/\s?S)")
_NUMBER_RE = re.compile(r"(?<![\d.,])(\d{1,3}(?:[.,]\d{1,2})?)(?![\d])")
_DASHES_RE = re.compile(r"(?<![\d])[-_\u2013\u2014]{2,}")
_CONFUSABLE = str.maketrans({"O": "0", "Q": "0", "D": "0", "I": "1", "L": "1", "|": "1",
                             "S": "5", "B": "8", "Z": "2"})
# in a speed a ':' is a seven-segment '1' too
_SPEED_CONFUSABLE = str.maketrans({**{chr(k): v for k, v in _CONFUSABLE.items()}, ":": "1"})
_DIGITISH_RUN = re.compile(r"[0-9OQDIL|SBZ:./\-]{3,}")  # applied after upper-casing


@dataclass(frozen=True)
class Reading:
    """One field's parse: a value (or None) and a flag saying what happened."""

    value: object
    flag: str  # ok | unreadable | dashes


def _digitise(text: str) -> str:
    """Replace letters OCR confuses with digits inside mostly-digit runs (e.g. 'l0:2S:55')."""

    def fix(match: re.Match[str]) -> str:
        run = match.group(0)
        digits = sum(c.isdigit() for c in run)
        return run.translate(_CONFUSABLE) if digits * 2 >= len(run) - run.count(":") else run

    return _DIGITISH_RUN.sub(fix, text)


_SHORT_NUMBERISH = re.compile(r"(?<![A-Z0-9:])([0-9OQDILSBZ:]{1,3}(?:[.,][0-9OQDILSBZ]{1,2})?)"
                              r"(?=\s*(?:KM|KPH|MPH|M\s?/|$))")


def _digitise_speed(text: str) -> str:
    """Fix letter/digit confusions in the short number just before a unit ('S5 MPH' -> '55')."""

    def fix(match: re.Match[str]) -> str:
        token, lead = match.group(1), ""
        if token.startswith(":") and match.start() > 0 and not text[match.start() - 1].isspace():
            token, lead = token[1:], ":"  # a label's colon ('速度:0.0km/h'), not a '1'
        before_unit = bool(UNIT_RE.match(text[match.end():].lstrip()))
        if any(c.isdigit() for c in token) or before_unit:  # 'O MPH' is a stopped car
            return lead + token.translate(_SPEED_CONFUSABLE)
        return lead + token

    return _SHORT_NUMBERISH.sub(fix, text)


# a date whose time follows with no space ('2019-11-1011:37:01': OCR dropped the gap)
_GLUED_DATE_TIME = re.compile(r"(\d{4}[-/.]\d{1,2}[-/.]\d{2}|\d{1,2}[-/.]\d{1,2}[-/.]\d{4})"
                              r"(\d{1,2}[:.]\d{2}[:.]\d{2})")


# dashes OCR reads for a minus sign or a date's hyphen: en and em dash, minus, hyphen, fullwidth
_DASHES: Final = str.maketrans({c: "-" for c in "\u2010\u2011\u2012\u2013\u2014\u2212\uff0d"})


def _normalise(text: str) -> str:
    text = text.upper().replace("\u2236", ":").replace("\uff1a", ":").replace(";", ":")
    return _GLUED_DATE_TIME.sub(r"\1 \2", text.translate(_DASHES))


def overlay_text(text: str) -> str:
    """OCR text as the field finders read it: upper case, one kind of colon and of dash, a
    glued date and time apart, seven-segment '1's read as colons restored."""
    return seven_segment(_normalise(text))


def _find_time(text: str) -> dt.time | None:
    match = _TIME_RE.search(text)
    if not match:
        return None
    hour, minute, second = (int(g.replace(" ", "")) for g in match.groups()[:3])
    meridiem = match.group(4)
    if meridiem:
        if not 1 <= hour <= 12:
            return None
        hour = hour % 12 + (12 if meridiem == "P" else 0)
    if hour > 23 or minute > 59 or second > 59:
        return None
    return dt.time(hour, minute, second)


def _find_date(text: str, date_order: str) -> dt.date | None:
    candidates: list[tuple[int, int, int]] = []
    if match := _YMD_RE.search(text):
        candidates.append(tuple(int(g) for g in match.groups()))  # type: ignore[arg-type]
    elif match := _NAMED_RE.search(text):
        month = _MONTHS.get(match.group(2)[:3])
        if month:
            candidates.append((int(match.group(3)), month, int(match.group(1))))
    elif match := _XXY_RE.search(text):
        a, b, year = (int(g) for g in match.groups())
        year += 2000 if year < 100 else 0
        candidates.append((year, b, a) if date_order == "DMY" else (year, a, b))
    for year, month, day in candidates:
        if BUDDHIST_ERA_YEARS[0] <= year <= BUDDHIST_ERA_YEARS[1]:
            year -= BUDDHIST_ERA_OFFSET  # Thai solar calendar: 2566 BE is 2023 CE
        if not CAMERA_YEARS[0] <= year <= CAMERA_YEARS[1]:
            return None
        try:
            return dt.date(year, month, day)
        except ValueError:
            return None
    return None


# two-digit groups of a time or date where OCR may have read a seven-segment '1' as ':'
_SEGMENT_PAIR = r"([\d:]\s?[\d:])"
_SEGMENT_FIELDS = (
    re.compile(rf"(?<![\d:]){_SEGMENT_PAIR}\s?[:.]\s?{_SEGMENT_PAIR}\s?[:.]\s?{_SEGMENT_PAIR}(?!\d)"),
    re.compile(rf"(?<![\d:]){_SEGMENT_PAIR}\s?[-/.]\s?{_SEGMENT_PAIR}\s?[-/.]\s?(\d{{4}})(?!\d)"),
    re.compile(rf"(?<![\d:])(\d{{4}})\s?[-/.]\s?{_SEGMENT_PAIR}\s?[-/.]\s?{_SEGMENT_PAIR}(?![\d:])"),
)


def seven_segment(text: str) -> str:
    """Read ':' as '1' where a time's or date's digit belongs: OCR takes a seven-segment '1'
    (two short bars, one above the other) for a colon ('::/59:50' -> '11:59:50')."""

    def fix(match: re.Match[str]) -> str:
        out, last = [], match.start()
        for i in range(1, len(match.groups()) + 1):
            out.append(text[last:match.start(i)])
            out.append(match.group(i).replace(" ", "").replace(":", "1"))
            last = match.end(i)
        out.append(text[last:match.end()])
        return "".join(out)

    for pattern in _SEGMENT_FIELDS:
        text = pattern.sub(fix, text)
    return text


def seven_segment_ones(text: str) -> bool:
    """Whether `text` reads as a time, date or speed only once seven-segment '1's taken for
    colons are put back: the mark of an LED-style display."""
    norm = _digitise(_normalise(text))
    return seven_segment(norm) != norm or _digitise_speed(norm).count(":") < norm.count(":")


def _text_variants(text: str) -> tuple[str, ...]:
    """The text as read, then with digit confusions fixed in mostly-digit runs, then with
    seven-segment '1's restored, then with every confusion fixed in every digit-ish run (a
    seven-segment ':::S9:SO' has too few digits left for the mostly-digit rule): each is
    taken only if a whole time or date parses from it."""
    norm = _normalise(text)
    forced = _DIGITISH_RUN.sub(lambda m: m.group(0).translate(_CONFUSABLE), norm)
    return norm, _digitise(norm), seven_segment(_digitise(norm)), seven_segment(forced)


def digits_shown(text: str) -> str:
    """The digits a text shows, once letters read for digits ('S' for '5') are put right and
    seven-segment '1's read as colons restored: what two readings of one field compare."""
    return "".join(c for c in _text_variants(text)[-1] if c.isdigit())


def parse_clock(text: str, date_order: str = "YMD",
                fallback_date: dt.date | None = None) -> Reading:
    """Wall-clock datetime shown in `text`; the date may come from a separate field."""
    for variant in _text_variants(text):
        clock = _find_time(variant)
        if clock is None:
            continue
        date = _find_date(_TIME_RE.sub(" ", variant), date_order) or fallback_date
        if date is not None:
            return Reading(dt.datetime.combine(date, clock), "ok")
    return Reading(None, "unreadable")


def parse_date(text: str, date_order: str = "YMD") -> Reading:
    for variant in _text_variants(text):
        date = _find_date(variant, date_order)
        if date is not None:
            return Reading(date, "ok")
    return Reading(None, "unreadable")


def unit_of(token: str) -> str:
    token = token.replace(" ", "").replace("/", "")
    return {"KMH": "km/h", "KPH": "km/h", "MPH": "mph", "MS": "m/s"}[token]


def parse_speed(text: str, unit: str = "km/h") -> tuple[Reading, str]:
    """Speed as shown (in its unit) and that unit; '---' gives flag `dashes` and no value.

    With a unit in the text, the number just before it is taken (other numbers such as
    coordinates may share the crop); otherwise the crop's only number.
    """
    for variant in (_digitise_speed(_normalise(text)), _normalise(text)):
        unit_match = UNIT_RE.search(variant)
        head = variant[: unit_match.start()] if unit_match else variant
        found_unit = unit_of(unit_match.group(1)) if unit_match else unit
        if unit_match and _DASHES_RE.search(head[-6:]):
            return Reading(None, "dashes"), found_unit
        numbers = _NUMBER_RE.findall(head)
        if numbers and (unit_match or len(numbers) == 1):
            return Reading(float(numbers[-1].replace(",", ".")), "ok"), found_unit
        if unit_match:  # a labelled panel: the unit first (`KM/H 141`)
            tail = variant[unit_match.end():]
            if _DASHES_RE.match(tail.strip()):
                return Reading(None, "dashes"), found_unit
            if after := _NUMBER_RE.findall(tail):
                return Reading(float(after[0].replace(",", ".")), "ok"), found_unit
        if not unit_match and _DASHES_RE.search(variant):
            return Reading(None, "dashes"), found_unit
    return Reading(None, "unreadable"), unit


_COORD = r"(\d{1,3}\.\d{3,})"
_PREFIXED = {axis: re.compile(rf"(?<![A-Z])([{letters}])\s?{_COORD}")
             for axis, letters in (("lat", "NS"), ("lon", "EW"))}
_SUFFIXED = {axis: re.compile(rf"{_COORD}\s?°?\s?([{letters}])(?![A-Z])")
             for axis, letters in (("lat", "NS"), ("lon", "EW"))}
_SIGNED_RE = re.compile(r"(?<![\d.])-?\d{1,3}\.\d{3,}(?![\d.])")
_LONGITUDE_FIRST_RE = re.compile(r"^\D*(?:LON|LNG|经)")  # a longitude label before the first number


def _hemisphere_pair(text: str) -> tuple[float, float] | None:
    """(lat, lon) from hemisphere letters, all before their numbers or all after them."""
    for patterns, letter_first in ((_PREFIXED, True), (_SUFFIXED, False)):
        lat, lon = patterns["lat"].search(text), patterns["lon"].search(text)
        if lat and lon:
            values = []
            for match, negative in ((lat, "S"), (lon, "W")):
                letter, number = match.groups() if letter_first else match.groups()[::-1]
                values.append(-float(number) if letter == negative else float(number))
            return values[0], values[1]
    return None


def parse_position(text: str) -> Reading:
    """Latitude and longitude (degrees) shown in `text`: hemisphere letters (`N42.36010
    W71.05890`, `42.36010N`) or two signed decimals (`42.36010,-71.05890`), longitude first
    where a label says so (`LON`, `经度`)."""
    for variant in _text_variants(text):
        pair = _hemisphere_pair(variant)
        if pair is None:
            numbers = _SIGNED_RE.findall(variant)
            if len(numbers) < 2:
                continue
            pair = (float(numbers[0]), float(numbers[1]))
            if _LONGITUDE_FIRST_RE.match(variant):
                pair = pair[::-1]
        if abs(pair[0]) <= 90.0 and abs(pair[1]) <= 180.0:
            return Reading(pair, "ok")
    return Reading(None, "unreadable")


def to_mps(value: float, unit: str) -> float:
    return value * SPEED_UNITS_MPS[unit]
