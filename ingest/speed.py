"""Overlay speed per frame: range and acceleration checks, then distance along the drive clock.

The overlay speed is a step signal that updates about once a second. A reading outside
[0, max_speed] or implying more than `max_accel` from the last accepted reading is rejected,
unless the next readings agree with it (then the earlier reading was the odd one out and the
filter restarts). A reading the recogniser was unsure of (`Run.unsure`) is kept as shown but
flagged `low_confidence` and never used.

`dist_m` integrates a reconstruction of the true speed: each accepted reading is the speed
`lag_s` before it appeared (the profile's `speed_lag_s`), held while the overlay holds it and
ramped over one update interval to the next reading; gaps are bridged linearly.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Final

import numpy as np

from drivelake.ingest.overlay.parse import to_mps
from drivelake.ingest.overlay.track import Run, value_per_frame

AGREE_TO_RESTART: Final = 3
UPDATE_INTERVAL_S: Final = 1.0  # overlay speed refresh period
REST_FIT_READINGS: Final = 3  # readings a start from (or stop to) rest is extrapolated from


@dataclass
class SpeedTrack:
    overlay_speed: np.ndarray  # as shown, in the overlay's unit; NaN where none
    speed_mps: np.ndarray  # accepted; NaN where not
    speed_flag: list[str]
    dist_m: np.ndarray  # NaN everywhere when no speed was accepted


def _accept(readings: list[tuple[float, float]], max_speed_mps: float,
            max_accel_mps2: float) -> list[str]:
    """Flag each (t_s, v_mps) reading ok | out_of_range | accel."""
    flags = ["out_of_range" if not 0.0 <= v <= max_speed_mps else "" for _, v in readings]
    last: tuple[float, float] | None = None
    pending: list[int] = []
    for i, (t, v) in enumerate(readings):
        if flags[i]:
            continue
        plausible = last is None or abs(v - last[1]) <= max_accel_mps2 * max(t - last[0], 0.5)
        if plausible:
            flags[i], last, pending = "ok", (t, v), []
            continue
        flags[i] = "accel"
        pending.append(i)
        chain = [readings[j] for j in pending]
        if len(chain) >= AGREE_TO_RESTART and all(
                abs(b[1] - a[1]) <= max_accel_mps2 * max(b[0] - a[0], 0.5)
                for a, b in itertools.pairwise(chain)):
            for j in pending:
                flags[j] = "ok"
            last, pending = readings[pending[-1]], []
    return flags


def speed_samples(runs: list[tuple[float, float, float]],
                  lag_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, v_mps) knots of the reconstructed speed from (shown_from_s, shown_until_s, v) runs."""
    times, values = [], []
    for start_s, until_s, v in runs:
        times.append(start_s - lag_s)
        values.append(v)
        if until_s - start_s > 1.5 * UPDATE_INTERVAL_S:
            times.append(until_s - lag_s - UPDATE_INTERVAL_S)
            values.append(v)
    return _rest_edges(times, values)


def _rest_edges(times: list[float], values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Knots plus the moments the vehicle sets off from rest and comes to rest.

    Between a reading of 0 and the first moving one, a plain ramp would have the vehicle set off
    right after the 0 was read, up to a second early: at the speeds where it leaves a stop line
    that runs the odometer ~0.2-0.4 m ahead. Where the next readings show the acceleration, a
    least-squares line through them (constant acceleration, up to REST_FIT_READINGS readings)
    gives the start, where it reaches 0, and their speeds, which at walking pace whole-unit
    rounding makes up to 0.25 m/s wrong; the stop, alike, from the last readings before it.
    """
    speeds = list(values)
    edges: dict[int, float] = {}  # knot index -> the rest edge just before it
    for i in range(1, len(times)):
        if values[i - 1] == 0 < values[i]:
            span = range(i, min(i + REST_FIT_READINGS, len(times)))
        elif values[i] == 0 < values[i - 1]:
            span = range(max(i - REST_FIT_READINGS, 0), i)
        else:
            continue
        line = _rest_line([times[j] for j in span], [values[j] for j in span], values[i] > 0)
        if line is None:
            continue
        slope, intercept, used = line
        edge_s = -intercept / slope
        if times[i - 1] < edge_s < times[i]:
            edges[i] = edge_s
            for j in (list(span)[:used] if values[i] > 0 else list(span)[-used:]):
                speeds[j] = max(slope * times[j] + intercept, 0.0)
    out_t, out_v = [], []
    for i, (t, v) in enumerate(zip(times, speeds, strict=True)):
        if i in edges:
            out_t.append(edges[i])
            out_v.append(0.0)
        out_t.append(t)
        out_v.append(v)
    return np.asarray(out_t), np.asarray(out_v)


def _rest_line(times: list[float], values: list[float],
               rising: bool) -> tuple[float, float, int] | None:
    """(slope, intercept, readings used) of a least-squares line through the readings that
    still accelerate away from (or decelerate into) rest; None if fewer than 2 do."""
    t, v = np.asarray(times), np.asarray(values)
    steps = np.diff(v) if rising else -np.diff(v)
    keep = len(v) if (steps > 0).all() else int(np.argmin(steps > 0)) + 1
    t, v = (t[:keep], v[:keep]) if rising else (t[len(v) - keep:], v[len(v) - keep:])
    if len(t) < 2:
        return None
    slope, intercept = np.polyfit(t, v, 1)
    if (slope > 0) != rising or slope == 0:
        return None
    return float(slope), float(intercept), keep


def integrate_distance(t_s: np.ndarray, knot_t_s: np.ndarray, knot_v_mps: np.ndarray) -> np.ndarray:
    """Trapezoid integral over frame times of speed interpolated from knots; NaN if none."""
    out = np.full(len(t_s), np.nan)
    timed = ~np.isnan(t_s)
    if not len(knot_t_s) or not timed.any():
        return out
    idx = np.flatnonzero(timed)
    t = t_s[idx]
    v = np.interp(t, knot_t_s, knot_v_mps)
    steps = 0.5 * (v[1:] + v[:-1]) * np.clip(np.diff(t), 0.0, None)
    out[idx] = np.concatenate([[0.0], np.cumsum(steps)])
    return out


def speed_track(runs: list[Run] | None, utc_s: np.ndarray, max_speed_mps: float,
                max_accel_mps2: float, lag_s: float = 0.0) -> SpeedTrack:
    n = len(utc_s)
    shown = np.full(n, np.nan)
    speed = np.full(n, np.nan)
    if runs is None:
        return SpeedTrack(shown, speed, ["no_overlay"] * n, np.full(n, np.nan))
    flags = ["unreadable"] * n
    numeric = [r for r in runs if r.value is not None and r.value[0] != "dashes"
               and not r.unsure]
    readings = [(utc_s[r.start] if not np.isnan(utc_s[r.start]) else float(r.start),
                 to_mps(r.value[0], r.value[1])) for r in numeric]
    verdict = dict(zip((id(r) for r in numeric), _accept(readings, max_speed_mps, max_accel_mps2),
                       strict=True))
    for i, run in enumerate(value_per_frame(runs, n)):
        if run is None or run.value is None:
            continue
        if run.unsure:  # shown, but not read surely enough to use
            flags[i] = "low_confidence"
            if run.value[0] != "dashes":
                shown[i] = run.value[0]
            continue
        if run.value[0] == "dashes":
            flags[i] = "dashes"
            continue
        shown[i] = run.value[0]
        flags[i] = verdict[id(run)]
        if flags[i] == "ok":
            speed[i] = to_mps(run.value[0], run.value[1])
    frame_s = float(np.nanmedian(np.diff(utc_s))) if n > 1 else 0.0
    shown_runs = [(utc_s[r.start], utc_s[r.end] + frame_s, to_mps(*r.value)) for r in numeric
                  if verdict[id(r)] == "ok" and not np.isnan(utc_s[r.start])
                  and not np.isnan(utc_s[r.end])]
    knots = speed_samples(shown_runs, lag_s)
    return SpeedTrack(shown, speed, flags, integrate_distance(utc_s, *knots))
