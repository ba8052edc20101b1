"""Seven-segment digits read from which of their segments are lit.

PP-OCR reads LED digits well except the '1': two short bars with a gap, which it drops or
takes for an '8' ('11 KM/H' read as '88KM/H' with 0.98 confidence). Here the crop is
binarised, straightened (LED digits lean: a few leans are tried, the surest reading kept),
cut into glyphs, and each glyph as tall as the digits is decoded from seven windows, one per
segment. Separators (':', '.', '/', '-') are
told by their shape; anything else is a letter, whose span the caller reads with OCR.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

# of the text's height: the vertical gaps closed between segments (seven-segment gaps are
# ~0.1 of it; a colon's dots ~0.35 apart stay apart; 0.2 merged an LED '8' into '0' at 24 px)
SEGMENT_GAP_SHARE: Final = 0.15
TEXT_ROW_SHARE: Final = (0.02, 0.6)  # of a text row's pixels that are strokes
BORDER_COLUMN_SHARE: Final = 0.9  # a column lit on more of the rows is a border
SLANTS: Final = (0.0, 0.05, 0.1, 0.15, 0.2, -0.05)  # leans tried (x per pixel of height)
HEIGHT_TOLERANCE: Final = 0.06  # digits are within this share of their common height
FULL_HEIGHT_DIGITS: Final = "0235689"  # light 'a' and 'd': as tall as the digit line
SHORT_DIGITS: Final = "147"  # stop short of the top or bottom by half a segment
SHORT_DIGIT_GAP_SHARE: Final = 0.15  # ... by no more than this share of the line's height
SHORT_DIGIT_SHARE: Final = 0.7  # of the line's height: a glyph this tall is decoded in its rows
TALL_SHARE: Final = 0.8  # of the digit height: a shorter glyph is a separator or a letter
MIN_GLYPH_PX: Final = 5  # a shorter blob is no digit (and has no room for seven windows)
ONE_WIDTH_SHARE: Final = 0.45  # a glyph narrower than this share of its height: '1'
DOT_SHARE: Final = 0.35  # of the digit height: a blob no larger is a dot (':' or '.')
SPACE_ADVANCE: Final = 1.2  # of the digits' advance: a longer step holds a space
LETTER_PAD_SHARE: Final = 0.3  # of the digit height: padding of a letter span for OCR
LIT_SHARE: Final = 0.4  # of a segment's window lit: the segment is on
CLEAR_MARGIN: Final = 0.15  # a window this far from LIT_SHARE is surely on or off
# (rows, columns) of each segment's window, as shares of the glyph's box
_WINDOWS: Final = {
    "a": ((0.0, 0.2), (0.25, 0.75)), "g": ((0.4, 0.6), (0.25, 0.75)),
    "d": ((0.8, 1.0), (0.25, 0.75)),
    "f": ((0.15, 0.4), (0.0, 0.3)), "b": ((0.15, 0.4), (0.7, 1.0)),
    "e": ((0.6, 0.85), (0.0, 0.3)), "c": ((0.6, 0.85), (0.7, 1.0)),
}
# lit segments -> digit, with the common variants of 6, 7 and 9
_DIGITS: Final = {frozenset(k): v for k, v in (
    ("abcdef", "0"), ("bc", "1"), ("abdeg", "2"), ("abcdg", "3"), ("bcfg", "4"),
    ("acdfg", "5"), ("acdefg", "6"), ("cdefg", "6"), ("abc", "7"), ("abcf", "7"),
    ("abcdefg", "8"), ("abcdfg", "9"), ("abcfg", "9"))}


def text_height_px(crop: np.ndarray) -> int:
    """Height of the tallest band of rows holding bright strokes (Otsu on the crop); a row
    bright nearly all across is background (the sky below a corner panel), not text, as is a
    column bright nearly all down (a panel's border)."""
    _, bright = cv2.threshold(crop, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    bright = bright[:, bright.mean(axis=0) < BORDER_COLUMN_SHARE]
    lit = bright.sum(axis=1) / max(1, bright.shape[1])
    rows = (lit > TEXT_ROW_SHARE[0]) & (lit < TEXT_ROW_SHARE[1])
    best = run = 0
    for lit in rows:
        run = run + 1 if lit else 0
        best = max(best, run)
    return best


def gaps_closed(crop: np.ndarray) -> np.ndarray:
    """The crop with the vertical gaps between seven-segment strokes closed (a gapped '1'
    becomes one bar), not so far that a colon's dots join."""
    size = max(3, int(text_height_px(crop) * SEGMENT_GAP_SHARE) | 1)  # odd, not past it
    return cv2.morphologyEx(crop, cv2.MORPH_CLOSE, np.ones((size, 1), np.uint8))


@dataclass(frozen=True)
class Glyph:
    """One glyph: its character ('?' for a letter), columns in the crop and confidence."""

    char: str
    x0_px: int
    x1_px: int
    confidence: float = 1.0


@dataclass(frozen=True)
class SegmentReading:
    """A crop read glyph by glyph: `text` with '?' for each letter, `letter_spans_px` the
    column ranges of the letter runs (with any '/' between them, as in 'KM/H') to be read
    with OCR, in order, and `confidence` the least sure segment's margin (0-1)."""

    text: str
    letter_spans_px: list[tuple[int, int]]
    confidence: float


def _sheared(mask: np.ndarray, slant: float) -> np.ndarray:
    """The mask with a lean of `slant` (x shift per pixel of height, top to the right) undone."""
    height, width = mask.shape
    shear = np.float32([[1, slant, -slant * height], [0, 1, 0]])
    return cv2.warpAffine(mask, shear, (width, height), flags=cv2.INTER_NEAREST)


def _glyph_boxes(mask: np.ndarray) -> list[tuple[int, int, int, int, int]]:
    """(x0, y0, x1, y1, n_parts) of each glyph: blobs not touching the crop's top or bottom
    (the scene), grouped where their columns overlap (a colon's dots, a gapped segment)."""
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    height = mask.shape[0]
    blobs = sorted((x, y, x + w, y + h) for x, y, w, h, area in stats[1:]
                   if area >= 3 and y > 0 and y + h < height)
    glyphs: list[list[int]] = []
    for x0, y0, x1, y1 in blobs:
        last = glyphs[-1] if glyphs else None
        if last and min(x1, last[2]) - max(x0, last[0]) > 0.3 * min(x1 - x0, last[2] - last[0]):
            last[:] = [min(last[0], x0), min(last[1], y0), max(last[2], x1), max(last[3], y1),
                       last[4] + 1]
        else:
            glyphs.append([x0, y0, x1, y1, 1])
    return [tuple(g) for g in glyphs]


def _decoded(glyph: np.ndarray, n_parts: int) -> tuple[str, float]:
    """The digit a glyph shows (or '/', or '?'), with its least sure segment's margin; a
    narrow glyph of one part (its segments' gap closed) is a '1', of two a colon ('?')."""
    height, width = glyph.shape
    if height < MIN_GLYPH_PX:
        return "?", 0.0
    if width <= ONE_WIDTH_SHARE * height:
        return ("1", 1.0) if n_parts == 1 else ("?", 0.0)
    lit, margin = set(), 1.0
    for name, ((r0, r1), (c0, c1)) in _WINDOWS.items():
        window = glyph[round(r0 * height):max(round(r1 * height), round(r0 * height) + 1),
                       round(c0 * width):max(round(c1 * width), round(c0 * width) + 1)]
        share = float(window.mean())
        margin = min(margin, min(1.0, abs(share - LIT_SHARE) / CLEAR_MARGIN))
        if share > LIT_SHARE:
            lit.add(name)
    digit = _DIGITS.get(frozenset(lit))
    if digit is not None:
        return digit, 0.5 + 0.5 * margin
    ys, xs = np.nonzero(glyph)
    top, bottom = xs[ys < 0.3 * height], xs[ys > 0.7 * height]
    if len(top) and len(bottom) and top.mean() - bottom.mean() > 0.4 * width:
        return "/", 1.0
    return "?", 0.0


def _small_char(part: np.ndarray, n_parts: int, y0: int, digit_rows: tuple[int, int]) -> str:
    """':' (two dots stacked), '.' (a dot on the baseline), '-' (a flat bar) or '?'."""
    height, width = part.shape
    top, bottom = digit_rows
    size = bottom - top
    if n_parts == 2 and width <= DOT_SHARE * size:
        return ":"
    if n_parts == 1 and max(height, width) <= DOT_SHARE * size and y0 + height > top + 0.7 * size:
        return "."
    if n_parts == 1 and width >= 2 * height:
        return "-"
    return "?"


def _digit_line(boxes: list[tuple[int, int, int, int, int]], chars: list[str]):
    """(top, bottom, full) rows of the digits: the most common extent of the glyphs decoded as
    a digit that lights both 'a' and 'd' (full), or, where none is shown, of the '1's, '4's
    and '7's, which stop short of the top or bottom; None where no glyph is a digit."""
    extents = [(y0, y1) for (_, y0, _, y1, _), char in zip(boxes, chars, strict=True)
               if char in FULL_HEIGHT_DIGITS]
    full = bool(extents)
    extents = extents or [(y0, y1) for (_, y0, _, y1, _), char in zip(boxes, chars, strict=True)
                          if char in SHORT_DIGITS]
    if not extents:
        return None
    heights = [y1 - y0 for y0, y1 in extents]
    height = max(heights, key=lambda h: (
        sum(abs(g - h) <= HEIGHT_TOLERANCE * h for g in heights), h))
    line = [(y0, y1) for y0, y1 in extents if abs(y1 - y0 - height) <= HEIGHT_TOLERANCE * height]
    return int(np.median([t for t, _ in line])), int(np.median([b for _, b in line])), full


def _is_digit(char: str, y0: int, y1: int, line: tuple[int, int]) -> bool:
    """A decoded digit that fills the line's rows (a '1', '4' or '7' stops within half a
    segment of its top or bottom): a letter beside the digits ('O', 'S', the stem of a 'P')
    may decode as one, but is smaller."""
    top, bottom = line
    tolerance = HEIGHT_TOLERANCE * (bottom - top)
    if char in FULL_HEIGHT_DIGITS:
        return abs((y1 - y0) - (bottom - top)) <= tolerance
    reach = SHORT_DIGIT_GAP_SHARE * (bottom - top)
    return char in SHORT_DIGITS and top - tolerance <= y0 <= top + reach and (
        bottom - reach <= y1 <= bottom + tolerance)


def read_segments(crop: np.ndarray) -> SegmentReading | None:
    """The crop read as seven-segment glyphs; None where it shows no digit, or a glyph of the
    digits' height is none of them (not a seven-segment field, or a frame between two
    values). Letters drawn beside the digits ('MPH', 'AM') are '?', for OCR to read.

    LED digits lean: each lean in SLANTS is undone in turn and the surest reading kept (a lean
    measured from the strokes of two or three small glyphs was off by more than it).
    """
    closed = gaps_closed(crop)
    _, mask = cv2.threshold(closed, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    best: SegmentReading | None = None
    for slant in SLANTS:
        reading = _read_upright(_sheared(mask, slant), slant * crop.shape[0])
        if reading is not None and (best is None or reading.confidence > best.confidence):
            best = reading
    return best


def _read_upright(upright: np.ndarray, lean_px: float) -> SegmentReading | None:
    """read_segments of a mask whose lean (`lean_px` over its height) is undone."""
    boxes = _glyph_boxes(upright)
    decoded = [_decoded(upright[y0:y1, x0:x1], n) for x0, y0, x1, y1, n in boxes]
    line = _digit_line(boxes, [char for char, _ in decoded])
    if line is None:
        return None
    top, bottom, full = line
    line_px = bottom - top
    glyphs: list[Glyph] = []
    for (x0, y0, x1, y1, n_parts), (char, confidence) in zip(boxes, decoded, strict=True):
        height = y1 - y0
        if not top <= (y0 + y1) / 2 <= bottom:
            continue  # the scene above or below the text
        if height >= SHORT_DIGIT_SHARE * line_px and char != "1":
            # again in the line's rows: a '4' or '7' has no segment at the top or bottom (a
            # glyph narrow in them but not in its own box is no '1': a letter's stem)
            again = _decoded(upright[top:bottom, x0:x1], n_parts)
            char, confidence = again if again[0] != "1" else ("?", 0.0)
        if _is_digit(char, y0, y1, (top, bottom)):
            glyphs.append(Glyph(char, int(x0), int(x1), confidence))
            continue
        if full and abs(height - line_px) <= HEIGHT_TOLERANCE * line_px and char != "/":
            return None  # as tall as a digit, but none (letters may be as tall as a '1')
        if height < TALL_SHARE * line_px:
            char = _small_char(upright[y0:y1, x0:x1], n_parts, y0, (top, bottom))
        glyphs.append(Glyph(char if char in "/:.-" else "?", int(x0), int(x1)))
    return _joined(glyphs, line_px, lean_px)


def _spaced(before: Glyph, after: Glyph, advance_px: float) -> bool:
    """Whether a space separates two glyphs: between two digits, where the step between their
    right edges (a '1' lights only the right of its cell) is well over the digits' advance;
    between a letter and a digit, always."""
    if before.char.isdigit() and after.char.isdigit():
        return after.x1_px - before.x1_px > SPACE_ADVANCE * advance_px
    return (before.char == "?") != (after.char == "?") and "?" in (before.char + after.char) and (
        before.char.isdigit() or after.char.isdigit())


def _joined(glyphs: list[Glyph], line_px: int, lean_px: float) -> SegmentReading:
    """The glyphs as text and the spans of letter runs, in the crop's own (leaning) columns:
    widened by the lean and a little padding."""
    steps = [b.x1_px - a.x1_px for a, b in zip(glyphs, glyphs[1:])
             if a.char.isdigit() and b.char.isdigit()]
    advance = min(steps, default=float("inf"))
    text, spans, in_run = "", [], False
    for i, glyph in enumerate(glyphs):
        if i and _spaced(glyphs[i - 1], glyph, advance):
            text += " "
        text += glyph.char
        letter = glyph.char == "?" or (glyph.char == "/" and 0 < i < len(glyphs) - 1
                                       and glyphs[i - 1].char == glyphs[i + 1].char == "?")
        if letter and in_run:
            spans[-1] = (spans[-1][0], glyph.x1_px)
        elif letter:
            spans.append((glyph.x0_px, glyph.x1_px))
        in_run = letter
    pad = LETTER_PAD_SHARE * line_px
    widened = [(max(0, int(x0 - pad + min(0.0, lean_px))), int(x1 + pad + max(0.0, lean_px)))
               for x0, x1 in spans]
    return SegmentReading(text, widened, min((g.confidence for g in glyphs), default=0.0))
