"""Propose a camera's overlay boxes and format by finding date, time and speed text on frames.

Text is detected (with word boxes) in the top and bottom bands of a few frames, where
dashcams burn their overlay. Words that parse as a time, a date and a speed with its unit
become the clock, date and speed boxes (median over frames), padded so that wider values
(more speed digits, a two-digit hour) still fit.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from statistics import median
from typing import Final

import numpy as np

from drivelake.ingest.overlay import ocr
from drivelake.ingest.overlay.colour import is_yellow_text
from drivelake.ingest.overlay.ocr import Word
from drivelake.ingest.overlay.parse import (
    UNIT_RE,
    overlay_text,
    parse_position,
    seven_segment_ones,
    unit_of,
)
from drivelake.ingest.profile import OVERLAY_BOXES, OverlaySpec
from drivelake.media.video import is_image, iter_frames, probe

BAND_SHARE: Final = 0.2  # top and bottom fifth of the frame
SAMPLE_FRAMES: Final = 3
SAMPLE_SPAN_FRAMES: Final = 120
SAME_LINE_OVERLAP: Final = 0.5
JOIN_GAP_HEIGHTS: Final = 1.5  # date and time closer than this many text heights share a box
PAD_HEIGHTS: Final = 0.5
SPEED_DIGIT_HEIGHTS: Final = 0.8  # a digit's width is about 0.6 of the text height
RUN_GAP_HEIGHTS: Final = 0.6
POSITION_GAP_HEIGHTS: Final = 4.0  # latitude and longitude shown this far apart are one field
UPSCALE_BELOW_PX: Final = 640  # frames narrower than this (CIF recorders) are read twice
UPSCALED_WIDTH_PX: Final = 1280

_TIME_TOKEN = re.compile(r"(?<!\d)\d{1,2}\s?[:.]\s?\d\s?\d\s?[:.]\s?\d\s?\d(?!\d)")
_DATE_TOKEN = re.compile(r"\d{1,4}\s?[-/.]\s?\d{1,2}\s?[-/.]\s?\d{2,4}")
_NUMBERISH = re.compile(r"^[\d.,\-]+$|^-{2,}$")
_TIMEISH = re.compile(r"[\dOSIL|:]{2,}\s?[:.]\s?[\dOSIL|]{2}")  # a clock OCR may have garbled
_NO_NUMBER = "speed without digits"
_SUMMARY_LABEL = re.compile(r"\b(AVG|AVERAGE|MEAN|MAX|MAXIMUM|MIN|MOY|MOYENNE|MITTEL|MEDIA|"
                            r"PROMEDIO|TOP)\b|平均|最高|最大|Ø")
_MERIDIEM = re.compile(r"^[AP]\.?M\.?$")


@dataclass
class Proposal:
    """A proposed overlay spec for one frame size, with what could not be decided."""

    size_px: tuple[int, int]
    spec: OverlaySpec | None
    notes: list[str] = field(default_factory=list)
    words: list[str] = field(default_factory=list)

    def to_toml(self, camera: str = "scene") -> str:
        lines = [f"[{camera}]", f"size_px = [{self.size_px[0]}, {self.size_px[1]}]"]
        if self.spec is None:
            return "\n".join(lines + ["# no overlay text found"]) + "\n"
        lines.append(f"[{camera}.overlay]")
        for name in OVERLAY_BOXES:
            box = getattr(self.spec, name)
            if box is not None:
                lines.append(f"{name} = [{', '.join(str(int(v)) for v in box)}]")
        lines += [f'date_order = "{self.spec.date_order}"',
                  f'speed_unit = "{self.spec.speed_unit}"']
        if self.spec.seven_segment:
            lines.append("seven_segment = true")
        if self.spec.text_colour != "any":
            lines.append(f'text_colour = "{self.spec.text_colour}"')
        lines += [f"# {note}" for note in self.notes]
        return "\n".join(lines) + "\n"


def sample_frames(path: str | Path) -> list[np.ndarray]:
    """A few BGR frames spread over the first seconds of a video (or the image itself)."""
    import cv2

    if is_image(path):
        image = cv2.imread(str(path))
        if image is None:
            raise ValueError(f"{path}: cannot read as an image")
        return [image]
    span = min(SAMPLE_SPAN_FRAMES, probe(path).n_frames or SAMPLE_SPAN_FRAMES)
    wanted = set(np.linspace(0, span - 1, SAMPLE_FRAMES).astype(int).tolist())
    frames = []
    for frame in iter_frames([path]):
        if frame.index in wanted:
            frames.append(frame.bgr())
        if frame.index >= span - 1:
            break
    return frames


def _band_words(image: np.ndarray, whole_frame: bool = False) -> list[Word]:
    """Words in the top and bottom bands (or, with `whole_frame`, anywhere: widgets drawn over
    the middle of the picture); a small frame (CIF fleet recorders: 352 px) is read once more
    upscaled, as the detector misses faint text a few pixels tall (and, as often, finds at
    native size what it misses upscaled)."""
    import cv2

    height, width = image.shape[:2]
    band = height if whole_frame else int(height * BAND_SHARE)
    scales = (1.0, UPSCALED_WIDTH_PX / width) if width < UPSCALE_BELOW_PX else (1.0,)
    words = []
    for scale in scales:
        for y0 in ((0,) if whole_frame else (0, height - band)):
            crop = image[y0:y0 + band]
            if scale > 1.0:
                crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
            for w in ocr.detect_words(crop):
                words.append(Word(w.text, w.score, int(w.x0_px / scale),
                                  int(w.y0_px / scale) + y0, int(np.ceil(w.x1_px / scale)),
                                  int(np.ceil(w.y1_px / scale)) + y0))
    return words


def _reread_clocks(image: np.ndarray, words: list[Word]) -> list[Word]:
    """Words that look like a garbled clock (`::S9:50`) recognised again on their own crop.

    On a frame the detector's recogniser reads a line in context; on seven-segment digits it
    drops a '1' or takes one for a colon, so no time parses and no clock box is proposed, though
    the same text in a crop of its own (as the reader sees it) reads `: ::59:50`. Only words
    that do not already hold a time are read again, so the cost is a few crops a frame."""
    out = []
    for w in words:
        text = overlay_text(w.text)
        if _TIMEISH.search(text) and not _TIME_TOKEN.search(text):
            pad = round(0.2 * (w.y1_px - w.y0_px))
            crop = image[max(0, w.y0_px - pad):w.y1_px + pad, max(0, w.x0_px - pad):w.x1_px + pad]
            again, score = ocr.recognise(crop)
            if _TIME_TOKEN.search(overlay_text(again)):
                w = Word(again, score, w.x0_px, w.y0_px, w.x1_px, w.y1_px)
        out.append(w)
    return out


def _same_line(a: Word, b: Word) -> bool:
    overlap = min(a.y1_px, b.y1_px) - max(a.y0_px, b.y0_px)
    return overlap >= SAME_LINE_OVERLAP * min(a.y1_px - a.y0_px, b.y1_px - b.y0_px)


def _union(*words: Word) -> tuple[float, float, float, float]:
    return (min(w.x0_px for w in words), min(w.y0_px for w in words),
            max(w.x1_px for w in words), max(w.y1_px for w in words))


def _neighbours(members: list[Word], words: Iterable[Word]) -> tuple[float, float]:
    """x of the nearest other word's right edge to the left and left edge to the right."""
    x0, _, x1, _ = _union(*members)
    left, right = 0.0, float("inf")
    for other in words:
        if any(other is m for m in members) or not _same_line(members[0], other):
            continue
        if other.x1_px <= x0:
            left = max(left, other.x1_px)
        elif other.x0_px >= x1:
            right = min(right, other.x0_px)
    return left, right


def text_runs(words: list[Word]) -> list[Word]:
    """Words on one line with gaps under RUN_GAP_HEIGHTS text heights, joined: the detector
    splits CJK lines into single characters (`速`, `度`, `:`, `0`, `.`, `0`, `k`, `m`, `/`, `h`),
    and a field's value and unit are often apart (`47 KM/H`). Each run keeps the words too."""
    runs: list[list[Word]] = []
    for w in sorted(words, key=lambda w: (w.y0_px, w.x0_px)):
        for run in runs:
            last = run[-1]
            height = max(last.y1_px - last.y0_px, w.y1_px - w.y0_px)
            if _same_line(last, w) and 0 <= w.x0_px - last.x1_px <= RUN_GAP_HEIGHTS * height:
                run.append(w)
                break
        else:
            runs.append([w])
    out = []
    for run in runs:
        run.sort(key=lambda w: w.x0_px)
        text = "".join(w.text if len(w.text) == 1 else f" {w.text} " for w in run)
        x0, y0, x1, y1 = _union(*run)
        out.append(Word(" ".join(text.split()), min(w.score for w in run), int(x0), int(y0),
                        int(x1), int(y1)))
    return out


def _beside(w: Word, words: list[Word], left: bool, pattern: re.Pattern[str]) -> Word | None:
    """The nearest word on `w`'s line to its left (or right) whose text matches `pattern`,
    within RUN_GAP_HEIGHTS * 3 text heights."""
    reach = 3 * RUN_GAP_HEIGHTS * (w.y1_px - w.y0_px)

    def gap(o: Word) -> float:
        return w.x0_px - o.x1_px if left else o.x0_px - w.x1_px

    near = [o for o in words if o is not w and _same_line(o, w) and 0 <= gap(o) <= reach
            and pattern.match(o.text.strip().upper())]
    return min(near, key=gap, default=None)


def _below(label: Word, words: list[Word]) -> Word | None:
    """The number right under a label (a widget's `MPH` over its big `12`): the nearest
    numeric word whose top is within a label height of the label's bottom (a big number's box
    may reach up beside it), whose middle is below the label, and whose span overlaps it."""
    height = label.y1_px - label.y0_px
    under = [o for o in words if o is not label and _NUMBERISH.match(o.text.strip())
             and -height <= o.y0_px - label.y1_px <= 2 * height
             and (o.y0_px + o.y1_px) / 2 > label.y1_px
             and min(o.x1_px, label.x1_px) > max(o.x0_px, label.x0_px)]
    return min(under, key=lambda o: o.y0_px, default=None)


def _summary_speed(unit: Word, words: list[Word]) -> bool:
    """Whether a speed is labelled as an average or maximum (`MOYENNE`, `VITESSE MAX.`,
    `AVG`), by a word on its line before it or just above it: not the current speed."""
    height = unit.y1_px - unit.y0_px
    for o in words:
        beside = _same_line(o, unit) and o.x1_px <= unit.x0_px
        above = (o.y0_px < unit.y0_px and not _same_line(o, unit)
                 and unit.y0_px - o.y1_px <= 2 * height and o.x0_px < unit.x1_px
                 and o.x1_px > unit.x0_px - 3 * height)
        if (beside or above) and _SUMMARY_LABEL.search(o.text.upper()):
            return True
    return False


def _number_before_unit(members: list[Word]) -> bool:
    """Whether a speed's digits stand before its unit (`47 KM/H`), not after (`KM/H 141`)."""
    text = " ".join(m.text for m in sorted(members, key=lambda m: m.x0_px)).upper()
    unit = UNIT_RE.search(text)
    digit = re.search(r"\d", text)
    return not (unit and digit and digit.start() > unit.start())


def _find_fields(words: list[Word]) -> dict[str, list[Word]]:
    """The words that make up each overlay field (clock, date, speed) on one frame: a clock
    takes the AM/PM beside it, a unit the number before it (or, on labelled panels such as
    `KM/H 141`, after it)."""
    found: dict[str, list[Word]] = {}
    for w in words:
        upper = overlay_text(w.text)
        if "clock" not in found and _TIME_TOKEN.search(upper):
            meridiem = None if re.search(r"[AP]\.?M", upper) else _beside(w, words, False,
                                                                          _MERIDIEM)
            found["clock"] = [w, meridiem] if meridiem else [w]
        if "date" not in found and _DATE_TOKEN.search(_TIME_TOKEN.sub(" ", upper)):
            found["date"] = [w]
        if "speed" not in found and UNIT_RE.search(upper) and not _summary_speed(w, words):
            before, after = (part.strip() for part in UNIT_RE.split(upper, maxsplit=1)[::2])
            number = None
            if not _NUMBERISH.match(before or "x") and not _NUMBERISH.match(after or "x"):
                number = (_beside(w, words, True, _NUMBERISH)
                          or _beside(w, words, False, _NUMBERISH) or _below(w, words))
            found["speed"] = [number, w] if number else [w]
        if "position" not in found and parse_position(upper).value is not None:
            found["position"] = [w]
    if "position" not in found:  # latitude and longitude apart on one line (`Lat: ..  Lon: ..`)
        pairs = ((a, b) for a in words for b in words
                 if a is not b and _same_line(a, b)
                 and 0 <= b.x0_px - a.x1_px <= POSITION_GAP_HEIGHTS * (a.y1_px - a.y0_px))
        found["position"] = next(([a, b] for a, b in pairs
                                  if parse_position(f"{a.text} {b.text}").value is not None), [])
        if not found["position"]:
            del found["position"]
    return found


def _date_order(date_texts: list[str], twelve_hour: bool) -> tuple[str, str | None]:
    """The date order the texts show; where day and month are both <= 12 on every frame,
    month first if the camera shows a 12 h clock (as US cameras do), else day first (mph
    says nothing: British cameras show it with day-first dates)."""
    firsts, seconds = [], []
    for text in date_texts:
        match = re.search(r"(\d{1,4})\s?[-/.]\s?(\d{1,2})\s?[-/.]\s?(\d{2,4})", text)
        if not match:
            continue
        if len(match.group(1)) == 4:
            return "YMD", None
        firsts.append(int(match.group(1)))
        seconds.append(int(match.group(2)))
    if any(v > 12 for v in firsts):
        return "DMY", None
    if any(v > 12 for v in seconds):
        return "MDY", None
    guess = "MDY" if twelve_hour else "DMY"
    return guess, (f"date order is ambiguous on these frames (day and month both <= 12): "
                   f"{guess} assumed{' (a 12 h clock shown)' if twelve_hour else ''}; "
                   f"check date_order")


def _field_boxes(frames: list[np.ndarray], whole_frame: bool = False
                 ) -> tuple[dict[str, list[tuple[float, ...]]], dict[str, list[str]], list[str]]:
    """Per field, its padded box and text on each frame where it was found; every word."""
    height, width = frames[0].shape[:2]
    per_field: dict[str, list[tuple[float, ...]]] = {}
    texts: dict[str, list[str]] = {}
    all_words: list[str] = []
    for image in frames:
        words = _reread_clocks(image, _band_words(image, whole_frame))
        all_words += [w.text for w in words]
        words = words + [r for r in text_runs(words) if " " in r.text or len(r.text) > 1]
        for name, members in _find_fields(words).items():
            text = " ".join(m.text for m in members)
            stacked = len(members) == 2 and not _same_line(*members)
            if stacked:  # a label over its value: the box is the value's
                members = members[:1]
            box = _union(*members)
            left, right = _neighbours(members, words)
            pad = PAD_HEIGHTS * (box[3] - box[1])
            # a speed may grow by a digit on the side its number is (room for one more)
            grow = SPEED_DIGIT_HEIGHTS * (box[3] - box[1]) if name == "speed" else 0.0
            number_left = name == "speed" and _number_before_unit(members)
            x0 = max(box[0] - pad - (grow if number_left or stacked else 0.0), left + 1)
            x1 = min(box[2] + pad + (grow if stacked or not number_left else 0.0), right - 1,
                     width)
            y_pad = 0.2 * (box[3] - box[1])
            if name == "speed" and not any(c.isdigit() for c in text):
                name = _NO_NUMBER  # '--- MPH' before a fix: no width for the digits
            per_field.setdefault(name, []).append(
                (max(0.0, x0), max(0.0, box[1] - y_pad), x1, min(height, box[3] + y_pad)))
            texts.setdefault(name, []).append(text)
    for found in (per_field, texts):  # a speed box sized on digits where any frame shows them
        if _NO_NUMBER in found:
            found.setdefault("speed", found[_NO_NUMBER])
            del found[_NO_NUMBER]
    return per_field, texts, all_words


def propose(frames: list[np.ndarray]) -> Proposal:
    """Overlay spec proposed from `frames` (BGR, one size)."""
    if not frames:
        raise ValueError("no frames to look at")
    height, width = frames[0].shape[:2]
    per_field, texts, all_words = _field_boxes(frames)
    # a position too may be a widget over the picture (`Lat: .. Lon: ..` under a map)
    searched_whole = [name for name in ("clock", "speed", "position") if name not in per_field]
    if searched_whole:  # widgets over the picture, not in a band (one frame finds a position)
        looked_at = frames[:1] if searched_whole == ["position"] else frames
        wide_fields, wide_texts, more = _field_boxes(looked_at, whole_frame=True)
        all_words += more
        for name in wide_fields.keys() - per_field.keys():
            per_field[name], texts[name] = wide_fields[name], wide_texts[name]
    proposal = Proposal((width, height), None, words=all_words)
    if "clock" not in per_field:
        proposal.notes.append("no time of day (HH:MM:SS) found anywhere in the frame")
        return proposal
    found_wide = [name for name in searched_whole if name in per_field]
    if found_wide:
        proposal.notes.append(f"{' and '.join(found_wide)} found outside the top and bottom "
                              f"bands (searched over the whole frame): check the box")
    boxes = {n: tuple(median(b[i] for b in bs) for i in range(4)) for n, bs in per_field.items()}
    clock = boxes["clock"]
    date = boxes.get("date")
    if date is not None and date != clock:
        gap = max(date[0] - clock[2], clock[0] - date[2])
        one_line = on_one_line(date, clock)
        if one_line and gap <= JOIN_GAP_HEIGHTS * (clock[3] - clock[1]):  # one box for both
            clock, date = tuple(min(a, b) if i < 2 else max(a, b)
                                for i, (a, b) in enumerate(zip(clock, date, strict=True))), None
        elif not one_line:  # two lines: padded boxes that overlap part halfway between them
            clock, date = _parted(clock, date)
    elif date == clock:
        date = None
    unit = "km/h"
    if "speed" in texts:
        unit_match = UNIT_RE.search(texts["speed"][0].upper())
        unit = unit_of(unit_match.group(1)) if unit_match else unit
    else:
        proposal.notes.append("no speed with a unit found")
    twelve_hour = any(re.search(r"[AP]\.?M", t.upper()) for t in texts["clock"])
    order, note = _date_order(texts.get("date", []), twelve_hour)
    if note:
        proposal.notes.append(note)
    if "date" not in boxes:
        proposal.notes.append("no date found; times will carry no date")
    segments = any(seven_segment_ones(t) for name in ("clock", "date", "speed")
                   for t in texts.get(name, []))
    if segments:
        proposal.notes.append("seven-segment digits (a '1' read as ':'): each field read as "
                              "shown and with the gaps between segments closed")
    colour = _text_colour(frames, boxes)
    if colour != "any":
        proposal.notes.append(f"{colour} text: read where the pixels are {colour} (the scene "
                              f"behind it is left out)")
    proposal.spec = OverlaySpec(clock_box_px=_int_box(clock), date_box_px=_int_box(date),
                                speed_box_px=_int_box(boxes.get("speed")),
                                position_box_px=_int_box(boxes.get("position")),
                                date_order=order, speed_unit=unit, seven_segment=segments,
                                text_colour=colour)
    return proposal


def _text_colour(frames: list[np.ndarray], boxes: dict[str, tuple[float, ...]]) -> str:
    """"yellow" where the time, date and speed boxes each show yellow text on most frames,
    else "any" (one field in white, or a yellow taxi behind white text for a frame)."""
    def yellow_share(box: tuple[float, ...]) -> float:
        x0, y0, x1, y1 = (int(v) for v in box)
        return float(np.mean([is_yellow_text(image[y0:y1, x0:x1]) for image in frames]))

    fields = [box for name, box in boxes.items() if name in ("clock", "date", "speed")]
    yellow = frames[0].ndim == 3 and all(yellow_share(box) > 0.5 for box in fields)
    return "yellow" if yellow else "any"


def on_one_line(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Whether two field boxes (x0, y0, x1, y1) are on one line: side by side (overlapping
    in x by at most SAME_LINE_OVERLAP of the narrower) with centres less than half the lower
    box's height apart. Centres, not overlap in height: on stacked seven-segment panels the
    word boxes are twice the text's height, so a date's and the time's below it overlap
    (by exactly half, once padded, on one simulated panel), though one is under the other."""
    x_overlap = min(a[2], b[2]) - max(a[0], b[0])
    side_by_side = x_overlap <= SAME_LINE_OVERLAP * min(a[2] - a[0], b[2] - b[0])
    centre_gap = abs(a[1] + a[3] - b[1] - b[3]) / 2
    return side_by_side and centre_gap <= (1 - SAME_LINE_OVERLAP) * min(a[3] - a[1],
                                                                          b[3] - b[1])


def _parted(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[tuple[float, ...], ...]:
    """Two stacked boxes cut apart where they overlap, at the middle of their centres, so
    that neither crop holds half of the other line's text."""
    upper, lower = (a, b) if a[1] + a[3] <= b[1] + b[3] else (b, a)
    if upper[3] <= lower[1]:
        return a, b
    cut = (upper[1] + upper[3] + lower[1] + lower[3]) / 4
    upper, lower = (*upper[:3], cut), (lower[0], cut, *lower[2:])
    return (upper, lower) if a[1] + a[3] <= b[1] + b[3] else (lower, upper)


def _int_box(box) -> tuple[float, float, float, float] | None:
    if box is None:
        return None
    return (float(int(box[0])), float(int(box[1])), float(int(np.ceil(box[2]))),
            float(int(np.ceil(box[3]))))
