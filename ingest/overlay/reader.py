"""Read a camera's overlay (time, date, speed) over a whole recording in one decode pass."""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from drivelake.ingest.overlay import ocr
from drivelake.ingest.overlay.colour import yellow_only
from drivelake.ingest.overlay.parse import (
    digits_shown,
    parse_clock,
    parse_date,
    parse_position,
    parse_speed,
)
from drivelake.ingest.overlay.segments import SegmentReading, gaps_closed, read_segments
from drivelake.ingest.overlay.track import (
    MIN_READ_SCORE,
    FieldTracker,
    Run,
    Tick,
    score_per_frame,
    value_per_frame,
)
from drivelake.ingest.profile import CameraSpec, OverlaySpec
from drivelake.media.video import Frame, VideoError, is_image, iter_frames, probe

NO_DATE = dt.date(1900, 1, 1)  # stands in while the date is read from its own box
_HALF_DAY: Final = dt.timedelta(hours=12)
SURE_SCORE: Final = 0.9  # a reading less sure than this is read again with the gaps closed
MIN_RUN_FRAMES: Final = 3  # at MIN_RUN_FPS or more, a reading on fewer frames is a misreading
MIN_RUN_FPS: Final = 10.0


@dataclass
class OverlayRead:
    """Per-frame container times and the runs of each overlay field."""

    pts_s: np.ndarray
    segment: np.ndarray
    width_px: int
    height_px: int
    clock_runs: list[Run]
    date_runs: list[Run] | None
    speed_runs: list[Run] | None
    speed_unit: str
    n_recognised: int
    decode_error: str | None = None
    position_runs: list[Run] | None = None

    @property
    def n_frames(self) -> int:
        return len(self.pts_s)

    def time_only(self) -> bool:
        """Whether the overlay shows a time of day and no date (no date box, none in the text)."""
        return not self.date_runs and any(
            r.value is not None and r.value.date() == NO_DATE for r in self.clock_runs)

    def confidence(self, field: str) -> np.ndarray:
        """Per frame, the recogniser's confidence (0-1, its least sure character) in the
        reading of `field` (clock, date, speed, position) shown there; NaN where none."""
        runs = {"clock": self.clock_runs, "date": self.date_runs, "speed": self.speed_runs,
                "position": self.position_runs}[field]
        return score_per_frame(runs or [], self.n_frames)

    def unsure(self, field: str) -> np.ndarray:
        """Frames whose reading of `field` is less sure than MIN_READ_SCORE: flagged
        `low_confidence`, never used as a value."""
        return self.confidence(field) < MIN_READ_SCORE

    def first_time_of_day(self) -> dt.time | None:
        return next((r.value.time() for r in self.clock_runs if r.value is not None), None)

    def overlay_times(self, on_date: dt.date | None = None) -> list[dt.datetime | None]:
        """What the overlay's clock (and date) show on each frame, as naive local datetimes.

        A time-only overlay's times fall on `on_date` (the next day after midnight); without
        it they are None.
        """
        clocks = value_per_frame(self.clock_runs, self.n_frames)
        dates = value_per_frame(self.date_runs, self.n_frames) if self.date_runs else None
        out: list[dt.datetime | None] = []
        last: dt.datetime | None = None
        for i, run in enumerate(clocks):
            value = run.value if run else None
            if value is not None and dates is not None:
                date_run = dates[i]
                value = (dt.datetime.combine(date_run.value, value.time())
                         if date_run and date_run.value else None)
            elif value is not None and value.date() == NO_DATE:
                value = None if on_date is None else dt.datetime.combine(on_date, value.time())
                if value is not None and last is not None and value < last - _HALF_DAY:
                    value += dt.timedelta(days=1)  # past midnight
                    on_date = value.date()
            out.append(value)
            last = value or last
        return out


def _digits(text: str) -> int:
    return sum(c.isdigit() for c in text)


_LETTER_RUN: Final = re.compile(r"\?+(?:/\?+)*")


def _segment_reading(crop: np.ndarray, parse: Callable[[str], object],
                     reading: SegmentReading):
    """(value, text, score) of a seven-segment crop decoded segment by segment, its letters
    ('MPH', 'AM') recognised by OCR; None where it does not parse."""
    words = [ocr.recognise(crop[:, x0:x1]) for x0, x1 in reading.letter_spans_px]
    if len(words) != len(_LETTER_RUN.findall(reading.text)):
        return None
    texts = iter(word for word, _ in words)
    text = _LETTER_RUN.sub(lambda _m: next(texts).replace(" ", ""), reading.text)
    value = parse(text)
    score = min([reading.confidence] + [score for _, score in words])
    return None if value is None else (value, text, score)


def _recognised(crop: np.ndarray, parse: Callable[[str], object], segments: bool = False,
                width_px: int | None = None):
    """(value, text, score) of one crop: OCR's reading (`_ocr_reading`), and on a camera whose
    profile says `seven_segment`, the segment-by-segment one where OCR dropped digits or read
    a '1' as '8' (`_ones_restored`)."""
    read = _ocr_reading(crop, parse, segments, width_px)
    if segments and crop.ndim == 2:
        return _ones_restored(crop, parse, read[1]) or read
    return read


def _ones_restored(crop: np.ndarray, parse: Callable[[str], object], ocr_text: str):
    """The crop decoded segment by segment (`segments.read_segments`, letters by OCR) where
    every segment is clear and OCR's digits are the decoded ones with some left out or a '1'
    read as '8': OCR drops a lone LED '7' or '1' (`MPH` for `7 MPH`) and takes '11' for '88'
    (`88KM/H` at 0.98), but does not otherwise invent digits; no other disagreement is decided
    for the segments, as LED faces other than the simulator's (square segments, narrow cells)
    decode wrongly as often as not. None where OCR's reading stands."""
    reading = read_segments(crop)
    if reading is None or reading.confidence < SURE_SCORE:
        return None
    decoded, shown = digits_shown(reading.text), digits_shown(ocr_text)
    pattern = "".join("[18]?" if c == "1" else f"{c}?" for c in decoded)
    if decoded == shown or not re.fullmatch(pattern, shown):
        return None
    return _segment_reading(crop, parse, reading)


def _ocr_reading(crop: np.ndarray, parse: Callable[[str], object], segments: bool,
                 width_px: int | None):
    """(value, text, score) of one crop by OCR, read as it is and, where that is not enough,
    with the gaps between seven-segment strokes closed (OCR takes a gapped '1' for ':' or
    drops it).

    Read as it is first; where that does not parse, or parses with less than SURE_SCORE, the
    closed crop too, and the surer reading kept. A camera whose profile says `seven_segment`
    is always read both ways, and of two readings that parse the one with more digits kept
    (then the surer): there OCR drops a thin '1' even when sure ('2MPH' at 0.999 for
    '21 MPH', closed '21MPH' at 0.87) but does not invent one, and closing, which joins a
    '1', can also merge an '8' into a '0' at some sizes, which the score then decides. Such a
    camera is also recognised with PP-OCR's default line padding (`ocr.DEFAULT_REC_WIDTH_PX`),
    as is any field given `width_px`.
    """
    width = width_px or (ocr.DEFAULT_REC_WIDTH_PX if segments else ocr.NARROW_REC_WIDTH_PX)
    text, score = ocr.recognise(crop, width)
    value = parse(text)
    if crop.ndim != 2 or not text or (value is not None and score >= SURE_SCORE
                                      and not segments):
        return value, text, score
    text2, score2 = ocr.recognise(gaps_closed(crop), width)
    if score2 < MIN_READ_SCORE or (value2 := parse(text2)) is None:
        return value, text, score
    if value is None:
        return value2, text2, score2
    rank = (lambda t, sc: (_digits(t), sc)) if segments else (lambda _t, sc: (0, sc))
    return (value2, text2, score2) if rank(text2, score2) > rank(text, score) else (
        value, text, score)


def _clock_reader(spec: OverlaySpec) -> Callable:
    fallback = NO_DATE  # the date from its own box, or from elsewhere (a time-only overlay)
    return lambda crop: _recognised(
        crop, lambda text: parse_clock(text, spec.date_order, fallback_date=fallback).value,
        spec.seven_segment)


def _date_reader(spec: OverlaySpec) -> Callable:
    return lambda crop: _recognised(crop, lambda text: parse_date(text, spec.date_order).value,
                                    spec.seven_segment)


def _speed_value(text: str, unit: str) -> object:
    reading, shown_unit = parse_speed(text, unit)
    if reading.flag == "dashes":
        return ("dashes", shown_unit)
    return None if reading.value is None else (reading.value, shown_unit)


def _speed_reader(spec: OverlaySpec) -> Callable:
    return lambda crop: _recognised(crop, lambda text: _speed_value(text, spec.speed_unit),
                                    spec.seven_segment)


def _position_reader(spec: OverlaySpec) -> Callable:
    """A position is a long line: padded as PP-OCR was trained it costs no more than the
    narrow padding there (26 vs 25 ms on a 288 px line), and keeps a longitude's minus sign
    (`Lon: -2.756414` read `Lon 2756414` with 96 px)."""
    return lambda crop: _recognised(crop, lambda text: parse_position(text).value,
                                    spec.seven_segment, ocr.DEFAULT_REC_WIDTH_PX)


def field_readers(spec: OverlaySpec) -> dict[str, tuple[tuple[float, float, float, float],
                                                       Callable]]:
    """Each field the profile declares: its box and the reader of one crop of it."""
    readers = {"clock": (spec.clock_box_px, _clock_reader(spec))}
    if spec.date_box_px:
        readers["date"] = (spec.date_box_px, _date_reader(spec))
    if spec.speed_box_px:
        readers["speed"] = (spec.speed_box_px, _speed_reader(spec))
    if spec.position_box_px:
        readers["position"] = (spec.position_box_px, _position_reader(spec))
    return readers


def _field_crop(frame: Frame, gray: np.ndarray, box: tuple[int, int, int, int],
                spec: OverlaySpec) -> np.ndarray:
    """What a field is tracked and read on: the luma in its box, or for a camera whose text
    is yellow, the luma where the pixels are yellow (`colour.yellow_only`)."""
    x0, y0, x1, y1 = box
    if spec.text_colour == "yellow":
        return yellow_only(gray[y0:y1, x0:x1], frame.cb(box))
    return gray[y0:y1, x0:x1]


def _one_second_on(value: object) -> dt.datetime | None:
    return value + dt.timedelta(seconds=1) if isinstance(value, dt.datetime) else None


def read_overlay(paths: Sequence[str | Path], camera: CameraSpec,
                 on_frame: Callable[[Frame], None] | None = None) -> OverlayRead:
    """Decode `paths` once, tracking every overlay field the camera's profile declares.

    A decode error part-way keeps the frames read so far and is reported in `decode_error`.
    """
    spec = camera.overlay
    assert spec is not None
    readers = field_readers(spec)
    fps = probe(paths[0]).fps if paths and not is_image(paths[0]) else 0.0
    min_run = MIN_RUN_FRAMES if fps >= MIN_RUN_FPS else 1
    ticks = {"clock": Tick(fps, _one_second_on)} if fps >= MIN_RUN_FPS else {}
    trackers = {name: FieldTracker(reader, ocr.executor(), min_run, ticks.get(name))
                for name, (_, reader) in readers.items()}
    pts: list[float] = []
    segments: list[int] = []
    boxes: dict[str, tuple[int, int, int, int]] = {}
    size = (0, 0)
    decode_error = None
    try:
        for frame in iter_frames(paths):
            gray = frame.gray()
            if not boxes:
                size = (gray.shape[1], gray.shape[0])
                boxes = {n: camera.scale_box(b, *size) for n, (b, _) in readers.items()}
            for name, box in boxes.items():
                trackers[name].push(frame.index, _field_crop(frame, gray, box, spec))
            pts.append(frame.pts_s)
            segments.append(frame.segment)
            if on_frame:
                on_frame(frame)
    except VideoError as exc:
        if not pts:
            raise
        decode_error = str(exc)
    runs = {name: t.finish() for name, t in trackers.items()}
    return OverlayRead(
        pts_s=np.asarray(pts, dtype=np.float64), segment=np.asarray(segments, dtype=np.int16),
        width_px=size[0], height_px=size[1], clock_runs=runs["clock"],
        date_runs=runs.get("date"), speed_runs=runs.get("speed"), speed_unit=spec.speed_unit,
        n_recognised=sum(t.n_recognised for t in trackers.values()), decode_error=decode_error,
        position_runs=runs.get("position"))
