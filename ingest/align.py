"""Find where a video without a clock sits in its drive log: its image motion against the log's
speed, cross-correlated over every offset the log allows.

The log is not resampled: a 0.5 Hz log interpolated between fixes smears each stop and start
by a second, which biases the offset. Instead, at each candidate offset the video's motion
(smoothed over `SMOOTH_S`) is read at the log's own sample times and the Pearson correlation
with the logged speeds is taken (scale-free, so the mount's pixels-per-metre does not matter).
Offsets are scanned every `COARSE_STEP_S`, then refined every `FINE_STEP_S` around the best.
Confidence is the peak correlation and the spread of the offsets that fit about as well: those
whose Fisher-z is within two standard errors (1/sqrt(n - 3), n log samples) of the peak's. A
drive at constant speed has no feature to align on, fits many offsets, and says so instead of
guessing; a distant second match widens the spread just the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ingest.drivelog import EARTH_RADIUS_M

COARSE_STEP_S: Final = 0.1
FINE_STEP_S: Final = 0.01
SMOOTH_S: Final = 0.4
MIN_OVERLAP_SHARE: Final = 0.6  # of the video that must lie inside the log at an offset
MIN_SAMPLES: Final = 6  # log samples inside the video at an offset
MIN_PEAK_R: Final = 0.5
MAX_SPREAD_S: Final = 0.5  # half the span of the offsets that fit as well as the best


@dataclass(frozen=True)
class Alignment:
    """`log_time = offset_s + video pts`; `ok` when the peak is strong and unambiguous."""

    offset_s: float
    peak_r: float
    spread_s: float  # half the span of the offsets that fit as well as the best
    n_samples: int
    overlap_share: float

    @property
    def ok(self) -> bool:
        return self.peak_r >= MIN_PEAK_R and self.spread_s <= MAX_SPREAD_S

    def evidence(self) -> str:
        return (f"log speed vs image motion: r = {self.peak_r:.2f} over {self.n_samples} log "
                f"samples, offsets within +-{self.spread_s:.2f} s fit as well, "
                f"{self.overlap_share:.0%} of the video inside the log")


def _smoothed(t_s: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finite samples of a per-frame signal, box-smoothed over SMOOTH_S of time."""
    ok = np.isfinite(t_s) & np.isfinite(values)
    t_s, values = t_s[ok], values[ok]
    lo = np.searchsorted(t_s, t_s - SMOOTH_S / 2)
    hi = np.searchsorted(t_s, t_s + SMOOTH_S / 2, side="right")
    cum = np.concatenate([[0.0], np.cumsum(values)])
    return t_s, (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)


class _Scorer:
    """Pearson r of logged speed against the video's motion read at the log times."""

    def __init__(self, video_t_s: np.ndarray, motion: np.ndarray, log_t_s: np.ndarray,
                 log_speed_mps: np.ndarray):
        self.t, self.m = video_t_s, motion
        self.log_t, self.log_v = log_t_s, log_speed_mps
        self.duration_s = float(video_t_s[-1] - video_t_s[0])

    def __call__(self, offset_s: float) -> tuple[float, float, int]:
        """(r, share of the video inside the log, log samples used) with the video starting
        at `offset_s`."""
        start, end = offset_s + self.t[0], offset_s + self.t[-1]
        lo, hi = np.searchsorted(self.log_t, [start, end])
        share = (min(end, self.log_t[-1]) - max(start, self.log_t[0])) / max(self.duration_s, 1e-9)
        if hi - lo < MIN_SAMPLES or share < MIN_OVERLAP_SHARE:
            return np.nan, max(0.0, share), hi - lo
        a = np.interp(self.log_t[lo:hi] - offset_s, self.t, self.m)
        b = self.log_v[lo:hi]
        a, b = a - a.mean(), b - b.mean()
        denom = np.sqrt((a * a).sum() * (b * b).sum())
        r = float((a * b).sum() / denom) if denom > 0 else np.nan
        return r, min(1.0, share), hi - lo


def _best(scorer: _Scorer, offsets: np.ndarray) -> tuple[np.ndarray, int]:
    r = np.array([scorer(o)[0] for o in offsets])
    return r, (int(np.nanargmax(r)) if not np.isnan(r).all() else -1)


def align_video_to_log(video_pts_s: np.ndarray, motion: np.ndarray, log_t_s: np.ndarray,
                       log_speed_mps: np.ndarray) -> Alignment | None:
    """The offset of the video in the log's time (both in seconds), or None where the two
    cannot overlap enough to tell."""
    t, m = _smoothed(np.asarray(video_pts_s, float), np.asarray(motion, float))
    keep = np.isfinite(log_t_s) & np.isfinite(log_speed_mps)
    log_t, log_v = np.asarray(log_t_s, float)[keep], np.asarray(log_speed_mps, float)[keep]
    if len(t) < 2 or len(log_t) < MIN_SAMPLES:
        return None
    scorer = _Scorer(t, m, log_t, log_v)
    pad_s = (1 - MIN_OVERLAP_SHARE) * scorer.duration_s
    coarse = np.arange(log_t[0] - t[0] - pad_s, log_t[-1] - t[-1] + pad_s + COARSE_STEP_S,
                       COARSE_STEP_S)
    r, best = _best(scorer, coarse)
    if best < 0:
        return None
    fine = coarse[best] + np.arange(-COARSE_STEP_S, COARSE_STEP_S + FINE_STEP_S / 2, FINE_STEP_S)
    _, fine_best = _best(scorer, fine)
    offset_s = float(fine[fine_best])
    peak_r, share, n = scorer(offset_s)
    z = np.arctanh(np.clip(r, -0.999999, 0.999999))
    z_peak = np.arctanh(min(peak_r, 0.999999))
    fits = coarse[z >= z_peak - 2.0 / np.sqrt(max(n - 3, 1))]
    spread_s = float(max(fits.max() - offset_s, offset_s - fits.min(), COARSE_STEP_S / 2))
    return Alignment(offset_s, peak_r, spread_s, n, float(share))


def log_speed(t_s: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray,
              speed_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """(times, speeds, source) of a log: its own speed column where it has one, else the speed
    between consecutive fixes (at their midpoint times)."""
    have = np.isfinite(speed_mps)
    if have.sum() >= max(2, 0.5 * len(speed_mps)):
        return t_s[have], speed_mps[have], "log speed"
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    dlat, dlon = np.diff(lat), np.diff(lon)
    h = np.sin(dlat / 2) ** 2 + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(dlon / 2) ** 2
    dist_m = 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.minimum(1.0, h)))
    dt_s = np.diff(t_s)
    keep = dt_s > 0
    return (0.5 * (t_s[:-1] + t_s[1:]))[keep], (dist_m[keep] / dt_s[keep]), "GPS positions"
