"""Seven-segment glyphs decoded from their lit segments (the '1' PP-OCR drops or reads as '8')."""

import re

import cv2
import numpy as np
import pytest

from drivelake.ingest.overlay.reader import _segment_reading
from drivelake.ingest.overlay.segments import read_segments
from drivelake.sim.overlay import _SevenSegment


def _panel(text: str, height_px: int, slant: float | None = None,
           background: int = 30) -> np.ndarray:
    """`text` in LED digits (letters in a small sans) on a dark panel, as a gray crop."""
    paint = _SevenSegment(height_px)
    crop = np.full((height_px * 2, paint.width(text) + height_px), background, np.uint8)
    frame = cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR)
    if slant is None:
        paint.draw(frame, text, height_px // 2, int(height_px * 1.5), (235, 235, 235), False)
    else:
        import drivelake.sim.overlay as sim_overlay
        kept, sim_overlay.SEGMENT_SLANT = sim_overlay.SEGMENT_SLANT, slant
        try:
            paint.draw(frame, text, height_px // 2, int(height_px * 1.5), (235, 235, 235), False)
        finally:
            sim_overlay.SEGMENT_SLANT = kept
    return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)


@pytest.mark.parametrize("height_px", [18, 24, 36])
@pytest.mark.parametrize(("text", "read"), [
    ("1 MPH", "1 ???"),
    ("11 KM/H", "11 ??/?"),
    ("21 MPH", "21 ???"),
    ("47", "47"),
    ("11:59:57 AM", "11:59:57 ??"),
    ("04.05.2026 11:59:50", "04.05.2026 11:59:50"),
    ("05/04/2026", "05/04/2026"),
    ("0123456789", "0123456789"),
])
def test_led_digits_and_separators_decode_and_letters_are_left_to_ocr(text, read, height_px):
    reading = read_segments(_panel(text, height_px))
    assert reading is not None and reading.text == read
    assert reading.confidence >= 0.9
    assert len(reading.letter_spans_px) == len(re.findall(r"\?+(?:/\?+)*", read))


@pytest.mark.parametrize("slant", [0.0, 0.08, 0.15])
def test_leaning_and_upright_led_digits_decode(slant):
    reading = read_segments(_panel("11:47:08", 24, slant))
    assert reading is not None and reading.text == "11:47:08"


def test_a_letter_span_covers_the_letters_only():
    crop = _panel("21 MPH", 24)
    reading = read_segments(crop)
    (x0, x1), = reading.letter_spans_px
    digits_end = 12 + _SevenSegment(24).width("21")
    assert digits_end - 2 <= x0 and x1 <= crop.shape[1]


def test_text_that_is_not_seven_segment_is_left_to_ocr():
    crop = np.full((48, 200), 30, np.uint8)
    cv2.putText(crop, "12:34", (10, 36), cv2.FONT_HERSHEY_SIMPLEX, 1.0, 235, 2, cv2.LINE_AA)
    reading = read_segments(crop)
    assert reading is None or reading.text != "12:34"


def test_a_blank_crop_reads_nothing():
    assert read_segments(np.full((40, 120), 30, np.uint8)) is None


def test_a_lone_led_one_is_read_with_its_unit():
    value, text, score = _segment_reading(_panel("1 MPH", 20), lambda t: t if "MPH" in t else None)
    assert text == "1 MPH" and score >= 0.9
