"""Overlays of many camera makes, found and read with no profile from the user.

Each simulated style (sim.overlay.CAMERA_STYLES) is rendered into a short drive; the overlay
is proposed from the video alone (as `drivelake calibrate` does) and read on every frame,
against the values the simulator drew.
"""

from __future__ import annotations

import datetime as dt

import pytest

from benchmarks.overlay_styles import exact_shares, style_drive
from drivelake.ingest.overlay.parse import parse_clock, parse_date, parse_position, parse_speed
from drivelake.ingest.overlay.per_file import proposed_camera, read_file
from drivelake.ingest.pipeline import ingest
from drivelake.sim.overlay import CAMERA_STYLES
from drivelake.warehouse import Lake, connect

SIZE = (960, 540)


@pytest.mark.parametrize("name", list(CAMERA_STYLES))
def test_each_camera_style_is_found_and_read_on_every_frame(tmp_path, name):
    video, _, truth = style_drive(tmp_path, CAMERA_STYLES[name], 3.0, 10.0, SIZE, seed=5)
    camera, _ = proposed_camera(video)
    shares = exact_shares(read_file(video, camera), truth)
    assert shares["all"] >= 0.99, shares
    # LED digits are recognised as such from the proposal's own readings, and no other font is
    assert camera.overlay.seven_segment == (CAMERA_STYLES[name].font == "segments")
    # yellow text is told from its colour on the frames, white text is not taken for it
    assert camera.overlay.text_colour == (
        "yellow" if CAMERA_STYLES[name].colour == "yellow" else "any")


def _yellow_seven_beside_a_grey_stripe():
    """`7 MPH` in yellow with a dark outline over a dark scene, a pale grey stripe of the
    text's own brightness just left of the `7` (the stripe OCR reads as a `1`)."""
    import cv2
    import numpy as np

    bgr = np.full((48, 170, 3), 60, np.uint8)
    yellow = (40, 215, 250)
    luma = round(0.114 * yellow[0] + 0.587 * yellow[1] + 0.299 * yellow[2])
    bgr[:, 10:16] = luma  # the grey stripe, as bright as the text
    for colour, thick in (((0, 0, 0), 5), (yellow, 2)):
        cv2.putText(bgr, "7 MPH", (22, 36), cv2.FONT_HERSHEY_SIMPLEX, 1.0, colour, thick,
                    cv2.LINE_AA)
    return bgr


def test_yellow_text_is_kept_and_a_grey_stripe_as_bright_beside_it_is_not():
    import cv2

    from drivelake.ingest.overlay.colour import is_yellow_text, yellow_only_bgr

    bgr = _yellow_seven_beside_a_grey_stripe()
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    kept = yellow_only_bgr(bgr)
    assert gray[:, 10:16].min() > 180 and kept[:, 10:16].max() == 0
    text = (cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb)[..., 2] < 60)  # the yellow strokes
    assert kept[text].min() > 120
    assert is_yellow_text(bgr)
    white = bgr.copy()
    white[text] = 235
    sand = white.copy()
    sand[~text] = (120, 170, 200)  # white text over a sunlit, sandy scene
    assert not is_yellow_text(white) and not is_yellow_text(sand)


def test_a_still_that_shows_only_the_time_of_day_reads_as_that_time(tmp_path):
    """No date shown: `overlay read` gives the time of day as shown, not nothing."""
    import cv2
    import numpy as np

    from drivelake.ingest.profile import CameraSpec, OverlaySpec

    image = np.full((360, 640, 3), 90, np.uint8)
    cv2.putText(image, "17:26:17", (20, 340), cv2.FONT_HERSHEY_SIMPLEX, 1.2, (255, 255, 255), 3)
    path = tmp_path / "kart.png"
    cv2.imwrite(str(path), image)
    camera = CameraSpec((640, 360), "*", OverlaySpec(clock_box_px=(10, 300, 240, 355)))
    [record] = read_file(path, camera)
    assert record["time"] == "17:26:17" and record["speed_mps"] is None
    assert record["time_conf"] > 0.9 and record["speed_conf"] is None  # no speed box


@pytest.mark.parametrize(("text", "value", "unit"), [
    ("KM/H 141", 141.0, "km/h"),  # a labelled panel: the unit first
    ("049km/h", 49.0, "km/h"),
    ("SPEED 48 KM/H", 48.0, "km/h"),
    (":7MPH", 17.0, "mph"),  # a seven-segment '1' read as ':'
    ("KM/H ---", None, "km/h"),
])
def test_speeds_of_labelled_glued_and_seven_segment_overlays(text, value, unit):
    reading, shown_unit = parse_speed(text)
    assert (reading.value, shown_unit) == (value, unit)


@pytest.mark.parametrize(("text", "expected"), [
    (":::59:50", dt.time(11, 59, 50)),
    ("11:59:5 :", dt.time(11, 59, 51)),
    ("04.05.2026 : 1:59:50", dt.time(11, 59, 50)),
    ("07:3 1:02 PM", dt.time(19, 31, 2)),
])
def test_seven_segment_ones_read_as_colons_or_split_by_a_space(text, expected):
    reading = parse_clock(text, fallback_date=dt.date(2026, 5, 4))
    assert reading.value.time() == expected


def test_a_seven_segment_date_keeps_its_ones():
    assert parse_date("14.:1.2026", "DMY").value == dt.date(2026, 11, 14)


@pytest.mark.parametrize(("text", "lat", "lon"), [
    ("N42.36012 W71.05891", 42.36012, -71.05891),
    ("GPS 42.36012,-71.05891", 42.36012, -71.05891),
    ("22.503036N 113.896144E", 22.503036, 113.896144),
    ("S33.86000 E151.20000", -33.86, 151.2),
    ("经度:113.896144 纬度:22.503036", 22.503036, 113.896144),  # longitude labelled first
])
def test_positions_shown_in_hemisphere_signed_and_labelled_forms(text, lat, lon):
    assert parse_position(text).value == (lat, lon)


def test_no_position_is_made_up_from_other_numbers():
    assert parse_position("SPEED 48 KM/H 2026-05-04").value is None
    assert parse_position("N95.00000 E10.00000").value is None  # no such latitude


def test_a_drive_without_a_log_gets_its_waypoints_from_the_overlay(tmp_path):
    src = tmp_path / "src"
    _, _, truth = style_drive(src, CAMERA_STYLES["stacked_gps"], 4.0, 10.0, SIZE, seed=5)
    (src / "P01" / "drive_01" / "drive_log.csv").unlink()
    lines: list[str] = []
    report = ingest(src, Lake(tmp_path / "lake"), progress=False, echo=lines.append)
    assert len(report.ingested) == 1
    assert any("waypoints from the positions the scene overlay shows" in line for line in lines)
    rows = connect(tmp_path / "lake").execute(
        "SELECT lat_deg, lon_deg, source FROM waypoints ORDER BY seq").fetchall()
    shown = {(f["shown_lat_deg"], f["shown_lon_deg"]) for f in truth}
    assert len(rows) >= 3 and {r[2] for r in rows} == {"overlay"}
    assert {(r[0], r[1]) for r in rows} <= shown


def test_a_time_only_overlay_is_dated_and_rolls_over_midnight():
    import numpy as np

    from drivelake.ingest.overlay.reader import NO_DATE, OverlayRead
    from drivelake.ingest.overlay.track import Run

    def at(h, m, s):
        return dt.datetime.combine(NO_DATE, dt.time(h, m, s))

    read = OverlayRead(np.arange(4) / 30.0, np.zeros(4, np.int16), 480, 270,
                       [Run(0, 1, at(23, 59, 59)), Run(2, 3, at(0, 0, 0))], None, None,
                       "km/h", 2)
    assert read.time_only()
    assert read.overlay_times() == [None] * 4  # no date to give it
    day = dt.date(2026, 5, 4)
    assert read.overlay_times(day) == [dt.datetime(2026, 5, 4, 23, 59, 59)] * 2 + [
        dt.datetime(2026, 5, 5, 0, 0, 0)] * 2


def test_a_position_widget_over_the_middle_of_the_picture_is_proposed():
    """Clock and speed in the bottom band, `Lat: .. Lon: ..` as four words under a map in the
    middle of the frame (as dashboard tools draw it): found by the whole-frame search."""
    import cv2
    import numpy as np

    from drivelake.ingest.overlay.detect import propose
    from drivelake.ingest.overlay.reader import field_readers

    frame = np.full((540, 960, 3), 90, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(frame, "2026-05-04 11:59:50", (20, 520), font, 0.9, (255, 255, 255), 2)
    cv2.putText(frame, "48 km/h", (780, 520), font, 0.9, (255, 255, 255), 2)
    cv2.putText(frame, "Lat: 38.10871   Lon: -90.21532", (520, 240), font, 0.7,
                (255, 255, 255), 2)
    spec = propose([frame]).spec
    assert spec is not None and spec.position_box_px is not None
    x0, y0, x1, y1 = (int(v) for v in spec.position_box_px)
    _, read = field_readers(spec)["position"]
    assert read(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)[y0:y1, x0:x1])[0] == (38.10871, -90.21532)


def test_a_minus_sign_read_as_a_dash_is_a_minus_sign():
    assert parse_position("Lat: 38.10871 Lon: \u201390.21532").value == (38.10871, -90.21532)
    assert parse_date("2026\u201305\u221204", "YMD").value == dt.date(2026, 5, 4)


@pytest.mark.parametrize(("date", "clock", "one_line"), [
    ((10, 5, 230, 40), (240, 6, 400, 41), True),  # `2026/05/04 12:00:02` in one band
    ((10, 5, 230, 40), (235, 30, 400, 66), False),  # the time a line lower, beside it
    # a stacked LED panel: padded word boxes twice the text's height, half overlapping in
    # height (proposed on one simulated seed), the time under the date's width
    ((11, 0, 232, 67), (28, 26, 168, 108), False),
])
def test_a_date_and_a_time_share_a_line_only_side_by_side(date, clock, one_line):
    from drivelake.ingest.overlay.detect import on_one_line

    assert on_one_line(date, clock) is one_line
