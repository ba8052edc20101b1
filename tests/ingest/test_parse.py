"""Overlay text -> time and speed across dashcam formats."""

import datetime as dt

import pytest

from drivelake.ingest.overlay.parse import parse_clock, parse_date, parse_speed, to_mps

D = dt.datetime


@pytest.mark.parametrize("text, order, expected", [
    ("GARMIN 2023-02-05 10:24:55 6.23771 -75.03802 7 KM/H", "YMD", D(2023, 2, 5, 10, 24, 55)),
    ("12:42:30 06/06/2021", "DMY", D(2021, 6, 6, 12, 42, 30)),
    ("13/04/2024 08:01:02", "DMY", D(2024, 4, 13, 8, 1, 2)),
    ("04/13/2024 08:01:02 PM", "MDY", D(2024, 4, 13, 20, 1, 2)),
    ("05/14/2026 12:03:58 AM", "MDY", D(2026, 5, 14, 0, 3, 58)),
    ("05 FEB 2023 01:02:03", "DMY", D(2023, 2, 5, 1, 2, 3)),
    ("2023.02.05 10.24.55", "YMD", D(2023, 2, 5, 10, 24, 55)),
    ("l0:2S:55 2023/O2/05", "YMD", D(2023, 2, 5, 10, 25, 55)),  # OCR letter/digit confusions
    ("14-07-24 23:59:59", "DMY", D(2024, 7, 14, 23, 59, 59)),  # two-digit year
    ("16/2/2566 - 11:58:05", "DMY", D(2023, 2, 16, 11, 58, 5)),  # Thai Buddhist era
    ("04:01:35.5 2021/09/24", "YMD", D(2021, 9, 24, 4, 1, 35)),  # tenths: the second shown
])
def test_clock_formats(text, order, expected):
    reading = parse_clock(text, order)
    assert (reading.value, reading.flag) == (expected, "ok")


@pytest.mark.parametrize("text", ["", "GARMIN", "25:61:00 2023-02-05", "2023-02-30 10:00:00",
                                  "10:24 2023-02-05"])
def test_impossible_or_partial_clocks_are_unreadable(text):
    assert parse_clock(text, "YMD").flag == "unreadable"


def test_time_without_date_uses_the_separate_date_field():
    read = parse_clock("10:00:01", fallback_date=dt.date(2026, 1, 2))
    assert read.value == D(2026, 1, 2, 10, 0, 1)
    assert parse_date("DATE 02/01/2026", "DMY").value == dt.date(2026, 1, 2)


@pytest.mark.parametrize("text, value, unit", [
    ("7 KM/H", 7.0, "km/h"), ("50MPH", 50.0, "mph"), ("12,5 km/h", 12.5, "km/h"),
    ("6.23771 -75.03802 7 KM/H", 7.0, "km/h"), ("88", 88.0, "km/h"), ("104 kph", 104.0, "km/h"),
    ("3.5 m/s", 3.5, "m/s"), ("S5 MPH", 55.0, "mph"), ("O MPH", 0.0, "mph"),
    ("O KM/H", 0.0, "km/h"), ("GARMIN 7 KM/H", 7.0, "km/h"),
])
def test_speed_formats(text, value, unit):
    reading, found = parse_speed(text, "km/h")
    assert (reading.value, reading.flag, found) == (value, "ok", unit)


@pytest.mark.parametrize("text", ["--- KM/H", "---", "-- mph"])
def test_dashes_mean_no_speed(text):
    assert parse_speed(text)[0].flag == "dashes"


def test_unit_conversion():
    assert to_mps(36, "km/h") == pytest.approx(10.0)
    assert to_mps(50, "mph") == pytest.approx(22.352)
