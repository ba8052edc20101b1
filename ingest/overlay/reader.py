"""Read a camera's overlay (time, date, speed) over a whole recording in one decode pass."""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivelake.ingest.overlay import ocr
from drivelake.ingest.overlay.parse import parse_clock, parse_date, parse_speed
from drivelake.ingest.overlay.track import FieldTracker, Run, value_per_frame
from drivelake.ingest.profile import CameraSpec, OverlaySpec
from drivelake.media.video import Frame, VideoError, iter_frames

_NO_DATE = dt.date(1900, 1, 1)  # stands in while the date is read from its own box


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

    @property
    def n_frames(self) -> int:
        return len(self.pts_s)

    def overlay_times(self) -> list[dt.datetime | None]:
        """What the overlay's clock (and date) show on each frame, as naive local datetimes."""
        clocks = value_per_frame(self.clock_runs, self.n_frames)
        dates = value_per_frame(self.date_runs, self.n_frames) if self.date_runs else None
        out: list[dt.datetime | None] = []
        for i, run in enumerate(clocks):
            value = run.value if run else None
            if value is not None and dates is not None:
                date_run = dates[i]
                value = (dt.datetime.combine(date_run.value, value.time())
                         if date_run and date_run.value else None)
            out.append(value)
        return out


def _clock_reader(spec: OverlaySpec) -> Callable:
    fallback = _NO_DATE if spec.date_box_px else None

    def read(crop: np.ndarray):
        text, score = ocr.recognise(crop)
        reading = parse_clock(text, spec.date_order, fallback_date=fallback)
        return reading.value, text, score

    return read


def _date_reader(spec: OverlaySpec) -> Callable:
    def read(crop: np.ndarray):
        text, score = ocr.recognise(crop)
        return parse_date(text, spec.date_order).value, text, score

    return read


def _speed_reader(spec: OverlaySpec) -> Callable:
    def read(crop: np.ndarray):
        text, score = ocr.recognise(crop)
        reading, unit = parse_speed(text, spec.speed_unit)
        value = ("dashes", unit) if reading.flag == "dashes" else (
            None if reading.value is None else (reading.value, unit))
        return value, text, score

    return read


def _fields(spec: OverlaySpec) -> dict[str, tuple[tuple[float, float, float, float], Callable]]:
    fields = {"clock": (spec.clock_box_px, _clock_reader(spec))}
    if spec.date_box_px:
        fields["date"] = (spec.date_box_px, _date_reader(spec))
    if spec.speed_box_px:
        fields["speed"] = (spec.speed_box_px, _speed_reader(spec))
    return fields


def read_overlay(paths: Sequence[str | Path], camera: CameraSpec,
                 on_frame: Callable[[Frame], None] | None = None) -> OverlayRead:
    """Decode `paths` once, tracking every overlay field the camera's profile declares.

    A decode error part-way keeps the frames read so far and is reported in `decode_error`.
    """
    spec = camera.overlay
    assert spec is not None
    fields = _fields(spec)
    trackers = {name: FieldTracker(reader, ocr.executor()) for name, (_, reader) in fields.items()}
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
                boxes = {n: camera.scale_box(b, *size) for n, (b, _) in fields.items()}
            for name, (x0, y0, x1, y1) in boxes.items():
                trackers[name].push(frame.index, gray[y0:y1, x0:x1])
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
        n_recognised=sum(t.n_recognised for t in trackers.values()), decode_error=decode_error)
