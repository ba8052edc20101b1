"""Seven-segment glyphs decoded from their lit segments (the '1' PP-OCR drops or reads as '8')."""

import re

import cv2
import numpy as np
import pytest

from drivelake.ingest.overlay.reader import _ones_restored, _segment_reading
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
    crop = _panel("1 MPH", 20)
    value, text, score = _segment_reading(crop, lambda t: t if "MPH" in t else None,
                                          read_segments(crop))
    assert text == "1 MPH" and score >= 0.9


@pytest.mark.parametrize(("shown", "ocr_text", "restored"), [
    ("11 MPH", "88MPH", "11 MPH"),  # '1's read as '8'
    ("21 MPH", "2MPH", "21 MPH"),  # a '1' dropped
    ("1 MPH", "MPH", "1 MPH"),
    ("7 MPH", "MPH", "7 MPH"),  # a lone '7' dropped
    ("28 MPH", "29 MPH", None),  # OCR's other digits are not overruled
    ("11 MPH", "11 MPH", None),  # agreeing: OCR's reading stands
])
def test_segments_overrule_ocr_only_where_it_dropped_digits_or_read_1_as_8(shown, ocr_text,
                                                                          restored):
    reading = _ones_restored(_panel(shown, 24), lambda t: t if "MPH" in t else None, ocr_text)
    assert (reading[1] if reading else None) == restored


def _square_led(text: str, height_px: int) -> np.ndarray:
    """`text` in another LED face than the simulator's: square, thick segments in narrow
    cells, upright, colon dots a third apart."""
    lit = {"0": "abcdef", "1": "bc", "2": "abdeg", "3": "abcdg", "4": "bcfg", "5": "acdfg",
           "6": "acdefg", "7": "abc", "8": "abcdefg", "9": "abcdfg"}
    h, w, t = height_px, int(height_px * 0.55), max(1, int(height_px * 0.2))
    crop = np.full((2 * h, (w + 3 * t) * len(text) + h), 20, np.uint8)
    x, top, mid = h // 2, h // 2, h // 2 + h // 2
    for ch in text:
        if ch == ":":
            for cy in (top + h // 3, top + 2 * h // 3):
                cv2.rectangle(crop, (x, cy - t // 2), (x + t, cy + t // 2), 230, -1)
            x += 3 * t
            continue
        bottom, right = top + h, x + w
        rects = {"a": (x + 1, top, right - 1, top + t), "d": (x + 1, bottom - t, right - 1, bottom),
                 "g": (x + 1, mid - t // 2, right - 1, mid + t // 2),
                 "f": (x, top + 1, x + t, mid - 1), "b": (right - t, top + 1, right, mid - 1),
                 "e": (x, mid + 1, x + t, bottom - 1), "c": (right - t, mid + 1, right, bottom - 1)}
        for segment in lit[ch]:
            cv2.rectangle(crop, rects[segment][:2], rects[segment][2:], 230, -1)
        x += w + 2 * t
    return cv2.GaussianBlur(crop, (3, 3), 0)


@pytest.mark.parametrize("height_px", [22, 30])
@pytest.mark.parametrize("text", ["20", "105"])
def test_another_led_face_keeps_ocr_reading(text, height_px):
    """The decoder was built on the simulator's bevelled segments; on square thick ones it
    decodes a '0' as '8' (`28` for `20`, all segments clear), so it must not overrule OCR."""
    from drivelake.ingest.overlay.reader import _recognised

    def parse(t):
        return int(t) if t.strip().isdigit() else None

    assert _recognised(_square_led(text, height_px), parse, segments=True)[0] == int(text)
