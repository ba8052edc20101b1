"""Overlay speed per frame: range and acceleration checks, then distance along the drive clock.

The overlay speed is a step signal that updates about once a second. A reading outside
[0, max_speed] or implying more than `max_accel` from the last accepted reading is rejected,
unless the next readings agree with it (then the earlier reading was the odd one out and the
filter restarts). `dist_m` integrates the accepted speed, linearly bridged over gaps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ingest.overlay.parse import to_mps
from ingest.overlay.track import Run, value_per_frame

AGREE_TO_RESTART: Final = 3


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
                for a, b in zip(chain, chain[1:], strict=False)):
            for j in pending:
                flags[j] = "ok"
            last, pending = readings[pending[-1]], []
    return flags


def integrate_distance(t_s: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    """Trapezoid integral of speed over time from the first timed frame; gaps bridged linearly."""
    out = np.full(len(t_s), np.nan)
    timed = ~np.isnan(t_s)
    known = timed & ~np.isnan(speed_mps)
    if not known.any():
        return out
    idx = np.flatnonzero(timed)
    t = t_s[idx]
    v = np.interp(t, t_s[known], speed_mps[known])
    steps = 0.5 * (v[1:] + v[:-1]) * np.clip(np.diff(t), 0.0, None)
    out[idx] = np.concatenate([[0.0], np.cumsum(steps)])
    return out


def speed_track(runs: list[Run] | None, utc_s: np.ndarray, max_speed_mps: float,
                max_accel_mps2: float) -> SpeedTrack:
    n = len(utc_s)
    shown = np.full(n, np.nan)
    speed = np.full(n, np.nan)
    if runs is None:
        return SpeedTrack(shown, speed, ["no_overlay"] * n, np.full(n, np.nan))
    flags = ["unreadable"] * n
    numeric = [r for r in runs if r.value is not None and r.value[0] != "dashes"]
    readings = [(utc_s[r.start] if not np.isnan(utc_s[r.start]) else float(r.start),
                 to_mps(r.value[0], r.value[1])) for r in numeric]
    verdict = dict(zip((id(r) for r in numeric), _accept(readings, max_speed_mps, max_accel_mps2),
                       strict=True))
    for i, run in enumerate(value_per_frame(runs, n)):
        if run is None or run.value is None:
            continue
        if run.value[0] == "dashes":
            flags[i] = "dashes"
            continue
        shown[i] = run.value[0]
        flags[i] = verdict[id(run)]
        if flags[i] == "ok":
            speed[i] = to_mps(run.value[0], run.value[1])
    return SpeedTrack(shown, speed, flags, integrate_distance(utc_s, speed))
