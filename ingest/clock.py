"""Fit the drive clock: a frame-accurate wall time for every frame from where the overlay ticks.

The overlay shows whole seconds. Each place where the shown second advances by one between two
neighbouring frames (a tick) says that the true second boundary lies between those frames'
container times; taking the midpoint, `local_s = a + b * pts_s` is fitted through all ticks of a
segment (the rate `b` only when the ticks span long enough to tell it from 1). Readings far
from the fitted line are OCR errors and are rejected; the clock stays continuous through
unreadable stretches.
"""

from __future__ import annotations

import datetime as dt
import itertools
import zoneinfo
from dataclasses import dataclass
from typing import Final

import numpy as np

EPOCH: Final = dt.datetime(1970, 1, 1)
MAX_RESIDUAL_S: Final = 2.0  # a reading this far from the consensus offset is an OCR error
MIN_TICKS_FOR_RATE: Final = 3
MIN_SPAN_FOR_RATE_S: Final = 20.0
MAX_RATE_ERROR: Final = 0.005  # a fitted rate beyond 1 +- this is not a clock: keep 1


@dataclass
class ClockFit:
    """Per-frame fitted local and UTC times, with per-frame flags and the fit's evidence."""

    local_s: np.ndarray  # seconds since 1970-01-01 in local wall time; NaN where unfitted
    utc_s: np.ndarray  # seconds since the Unix epoch; NaN where unfitted
    time_flag: list[str]
    n_ticks: int
    n_rejected_frames: int
    n_mismatched_frames: int  # accepted frames whose fitted second differs from the shown one


def _runs(shown_s: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index spans of equal, non-NaN shown seconds."""
    spans, start = [], None
    for i, value in enumerate(shown_s):
        if start is not None and (np.isnan(value) or value != shown_s[start]):
            spans.append((start, i - 1))
            start = None
        if start is None and not np.isnan(value):
            start = i
    if start is not None:
        spans.append((start, len(shown_s) - 1))
    return spans


def _fit_segment(shown_s: np.ndarray, pts_s: np.ndarray) -> tuple[float, float, int, np.ndarray]:
    """(a, b, n_ticks, accepted-frame mask) for one segment."""
    spans = _runs(shown_s)
    accepted = np.zeros(len(shown_s), dtype=bool)
    if not spans:
        return np.nan, 1.0, 0, accepted
    offsets = np.array([shown_s[s] - pts_s[s] for s, _ in spans])
    consensus = float(np.median(offsets))
    good = [span for span, off in zip(spans, offsets, strict=True)
            if abs(off - consensus) <= MAX_RESIDUAL_S]
    for s, e in good:
        accepted[s:e + 1] = True
    ticks_pts, ticks_s = [], []
    for (s0, e0), (s1, _) in itertools.pairwise(good):
        if s1 == e0 + 1 and shown_s[s1] - shown_s[s0] == 1.0:
            ticks_pts.append(0.5 * (pts_s[e0] + pts_s[s1]))
            ticks_s.append(shown_s[s1])
    t_pts, t_s = np.asarray(ticks_pts), np.asarray(ticks_s)
    rate = 1.0
    if len(t_pts) >= MIN_TICKS_FOR_RATE and np.ptp(t_pts) >= MIN_SPAN_FOR_RATE_S:
        fitted = float(np.polyfit(t_pts, t_s, 1)[0])
        rate = fitted if abs(fitted - 1.0) <= MAX_RATE_ERROR else 1.0
    if len(t_pts):
        a = float(np.median(t_s - rate * t_pts))
    else:  # no tick seen: centre each run inside its shown second
        a = float(np.median([shown_s[s] + 0.5 - 0.5 * (pts_s[s] + pts_s[e]) for s, e in good]))
    return a, rate, len(t_pts), accepted


def _to_utc_s(local_s: np.ndarray, time_zone: str) -> np.ndarray:
    """Local wall seconds -> Unix seconds; the UTC offset is looked up per distinct hour."""
    zone = zoneinfo.ZoneInfo(time_zone)
    out = np.full_like(local_s, np.nan)
    ok = ~np.isnan(local_s)
    hours = np.floor(local_s[ok] / 3600.0)
    offsets = {}
    for hour in np.unique(hours):
        wall = EPOCH + dt.timedelta(hours=float(hour))
        offsets[hour] = wall.replace(tzinfo=zone).utcoffset().total_seconds()
    out[ok] = local_s[ok] - np.array([offsets[h] for h in hours])
    return out


def fit_clock(shown: list[dt.datetime | None], pts_s: np.ndarray, segment: np.ndarray,
              time_zone: str, unsure: np.ndarray | None = None) -> ClockFit:
    """Fit each segment's clock from the overlay times shown on its frames; frames `unsure`
    marks (a reading the recogniser was not sure of) are left out and flagged
    `low_confidence`."""
    shown_s = np.array([(t - EPOCH).total_seconds() if t is not None else np.nan for t in shown])
    unsure = np.zeros(len(shown_s), bool) if unsure is None else np.asarray(unsure, bool)
    shown_s[unsure] = np.nan
    local_s = np.full(len(shown_s), np.nan)
    accepted = np.zeros(len(shown_s), dtype=bool)
    n_ticks = 0
    for seg in np.unique(segment):
        idx = np.flatnonzero(segment == seg)
        a, rate, ticks, ok = _fit_segment(shown_s[idx], pts_s[idx])
        n_ticks += ticks
        accepted[idx] = ok
        if not np.isnan(a):
            local_s[idx] = a + rate * pts_s[idx]
    fitted_second = np.floor(local_s + 1e-9)
    for start, end in _runs(shown_s):  # a whole reading off the fitted second is a misread
        run = slice(start, end + 1)
        if accepted[start] and np.mean(fitted_second[run] != shown_s[run]) > 0.5:
            accepted[start:end + 1] = False
    flags = ["ok" if accepted[i] else "low_confidence" if unsure[i] else
             "unreadable" if np.isnan(shown_s[i]) else "rejected" for i in range(len(shown_s))]
    mismatched = int(np.sum(accepted & (fitted_second != shown_s)))
    return ClockFit(local_s, _to_utc_s(local_s, time_zone), flags, n_ticks,
                    int(np.sum(~accepted & ~np.isnan(shown_s))), mismatched)
