"""Find where a video without a clock sits in its drive log: its image motion against the log's
speed, cross-correlated over every offset the log allows.

The log is not resampled: a 0.5 Hz log interpolated between fixes smears each stop and start
by a second, which biases the offset. Instead, at each candidate offset the video's motion is
read at the log's own sample times and the Pearson correlation with the logged speeds is taken
(scale-free, so the mount's pixels-per-metre does not matter). The motion is first smoothed
over `SMOOTH_LOG_INTERVALS` of the log's sample interval (at least `MIN_SMOOTH_S`, at most
`MAX_SMOOTH_SHARE` of the video: a short clip has few stops and starts to smooth away): the log
cannot see faster changes, the image motion's frame-to-frame noise is all above them, and a
symmetric window does not move the correlation's peak. Measured on three simulated cities at
1 Hz: accepted placements within 0.2 s went from 20 of 60 trials (0.4 s window) to 42 of 60.
Offsets are scanned every `COARSE_STEP_S`, then refined every `FINE_STEP_S` around the best.
Offsets are ranked by the correlation's significance, Fisher z * sqrt(n - 3): where the video
hangs off the log's end fewer samples are compared, and a near-perfect fit of a few of them is
weaker evidence than a good fit of all. Confidence is the peak correlation and a spread, the
larger of two: how far off the offsets lie that fit about as well (significance within one of
the peak's: a drive at constant speed fits many offsets, a distant second match widens it), and
how far the best offset moves when the log samples are bootstrapped (a few noisy samples can
make a sharp, wrong peak). A spread beyond `MAX_SPREAD_S` declines instead of guessing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from drivelake.ingest.drivelog import distance_m

COARSE_STEP_S: Final = 0.1
FINE_STEP_S: Final = 0.01
SMOOTH_LOG_INTERVALS: Final = 1.5
MIN_SMOOTH_S: Final = 0.4
MAX_SMOOTH_SHARE: Final = 0.1  # of the video's duration
MIN_OVERLAP_SHARE: Final = 0.6  # of the video that must lie inside the log at an offset
MIN_SAMPLES: Final = 6  # log samples inside the video at an offset
MIN_PEAK_R: Final = 0.5
FIT_BAND_SE: Final = 1.0  # offsets this close to the peak's significance fit as well
BOOTSTRAP_RUNS: Final = 40
BOOTSTRAP_RANGE_S: Final = 3.0  # each resample's best offset is sought this far either side
BOOTSTRAP_STEP_S: Final = 0.05
MAX_SPREAD_S: Final = 0.5


@dataclass(frozen=True)
class Alignment:
    """`log_time = offset_s + video pts`; `ok` when the peak is strong and unambiguous."""

    offset_s: float
    peak_r: float
    spread_s: float  # how far the offset may be off (see the module docstring)
    n_samples: int
    overlap_share: float

    @property
    def ok(self) -> bool:
        return self.peak_r >= MIN_PEAK_R and self.spread_s <= MAX_SPREAD_S

    def evidence(self) -> str:
        return (f"log speed vs image motion: r = {self.peak_r:.2f} over {self.n_samples} log "
                f"samples, offsets within +-{self.spread_s:.2f} s fit as well, "
                f"{self.overlap_share:.0%} of the video inside the log")


def box_smoothed(t_s: np.ndarray, values: np.ndarray,
              window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Finite samples of a per-frame signal, box-smoothed over `window_s` of time."""
    ok = np.isfinite(t_s) & np.isfinite(values)
    t_s, values = t_s[ok], values[ok]
    lo = np.searchsorted(t_s, t_s - window_s / 2)
    hi = np.searchsorted(t_s, t_s + window_s / 2, side="right")
    cum = np.concatenate([[0.0], np.cumsum(values)])
    return t_s, (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)


class _Scorer:
    """Pearson r of logged speed against the video's motion read at the log times."""

    def __init__(self, video_t_s: np.ndarray, motion: np.ndarray, log_t_s: np.ndarray,
                 log_speed_mps: np.ndarray):
        self.t, self.m = video_t_s, motion
        self.log_t, self.log_v = log_t_s, log_speed_mps
        self.duration_s = float(video_t_s[-1] - video_t_s[0])

    def __call__(self, offset_s: float,
                 weights: np.ndarray | None = None) -> tuple[float, float, int]:
        """(r, share of the video inside the log, log samples used) with the video starting
        at `offset_s`; `weights` (one per log sample) give a bootstrap resample's counts."""
        start, end = offset_s + self.t[0], offset_s + self.t[-1]
        lo, hi = np.searchsorted(self.log_t, [start, end])
        share = (min(end, self.log_t[-1]) - max(start, self.log_t[0])) / max(self.duration_s, 1e-9)
        if hi - lo < MIN_SAMPLES or share < MIN_OVERLAP_SHARE:
            return np.nan, max(0.0, share), hi - lo
        a = np.interp(self.log_t[lo:hi] - offset_s, self.t, self.m)
        b = self.log_v[lo:hi]
        w = np.ones(hi - lo) if weights is None else weights[lo:hi]
        if w.sum() <= 0:
            return np.nan, min(1.0, share), hi - lo
        a, b = a - np.average(a, weights=w), b - np.average(b, weights=w)
        denom = np.sqrt((w * a * a).sum() * (w * b * b).sum())
        r = float((w * a * b).sum() / denom) if denom > 0 else np.nan
        return r, min(1.0, share), hi - lo


def significance(r: float, n: int) -> float:
    """Fisher z * sqrt(n - 3): about one standard error per unit, comparable across overlaps."""
    return float(np.arctanh(np.clip(r, -0.999999, 0.999999)) * np.sqrt(max(n - 3, 1)))


def _best(scorer: _Scorer, offsets: np.ndarray,
          weights: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Each offset's significance (NaN where it cannot be scored) and the best one's index."""
    scored = [scorer(o, weights) for o in offsets]
    sig = np.array([np.nan if np.isnan(r) else significance(r, n) for r, _, n in scored])
    return sig, (int(np.nanargmax(sig)) if not np.isnan(sig).all() else -1)


def _bootstrap_spread_s(scorer: _Scorer, offset_s: float) -> float:
    """Half the 90% range of the best offset over resamples of the log samples (seeded:
    the same input gives the same answer)."""
    rng = np.random.default_rng(0)
    n = len(scorer.log_t)
    offsets = offset_s + np.arange(-BOOTSTRAP_RANGE_S, BOOTSTRAP_RANGE_S + BOOTSTRAP_STEP_S / 2,
                                   BOOTSTRAP_STEP_S)
    found = []
    for _ in range(BOOTSTRAP_RUNS):
        _, best = _best(scorer, offsets, rng.multinomial(n, np.full(n, 1.0 / n)).astype(float))
        if best >= 0:
            found.append(offsets[best])
    if len(found) < BOOTSTRAP_RUNS // 2:
        return BOOTSTRAP_RANGE_S
    low, high = np.quantile(found, [0.05, 0.95])
    return float(max(high - offset_s, offset_s - low))


def align_video_to_log(motion_t_s: np.ndarray, motion: np.ndarray, log_t_s: np.ndarray,
                       log_speed_mps: np.ndarray) -> Alignment | None:
    """The offset of video time in the log's time (`log_t = video_t + offset_s`), or None
    where the two cannot overlap enough to tell. `motion_t_s` are the video times the motion
    values describe (`MotionSignal.times_s`)."""
    keep = np.isfinite(log_t_s) & np.isfinite(log_speed_mps)
    log_t = np.asarray(log_t_s, float)[keep]
    log_v = np.asarray(log_speed_mps, float)[keep]
    if len(log_t) < MIN_SAMPLES:
        return None
    duration_s = float(np.nanmax(motion_t_s) - np.nanmin(motion_t_s)) if len(motion_t_s) else 0.0
    window_s = max(MIN_SMOOTH_S, min(SMOOTH_LOG_INTERVALS * float(np.median(np.diff(log_t))),
                                     MAX_SMOOTH_SHARE * duration_s))
    t, m = box_smoothed(np.asarray(motion_t_s, float), np.asarray(motion, float), window_s)
    if len(t) < 2:
        return None
    scorer = _Scorer(t, m, log_t, log_v)
    pad_s = (1 - MIN_OVERLAP_SHARE) * scorer.duration_s
    coarse = np.arange(log_t[0] - t[0] - pad_s, log_t[-1] - t[-1] + pad_s + COARSE_STEP_S,
                       COARSE_STEP_S)
    sig, best = _best(scorer, coarse)
    if best < 0:
        return None
    fine = coarse[best] + np.arange(-COARSE_STEP_S, COARSE_STEP_S + FINE_STEP_S / 2, FINE_STEP_S)
    _, fine_best = _best(scorer, fine)
    offset_s = float(fine[fine_best])
    peak_r, share, n = scorer(offset_s)
    fits = coarse[sig >= min(significance(peak_r, n), np.nanmax(sig)) - FIT_BAND_SE]
    spread_s = float(max(fits.max() - offset_s, offset_s - fits.min(), COARSE_STEP_S / 2,
                         _bootstrap_spread_s(scorer, offset_s)))
    return Alignment(offset_s, peak_r, spread_s, int(n), float(share))


def log_speed(t_s: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray,
              speed_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """(times, speeds, source) of a log: its own speed column where it has one, else the speed
    between consecutive fixes (at their midpoint times)."""
    have = np.isfinite(speed_mps)
    if have.sum() >= max(2, 0.5 * len(speed_mps)):
        return t_s[have], speed_mps[have], "log speed"
    dist_m = distance_m(lat_deg[:-1], lon_deg[:-1], lat_deg[1:], lon_deg[1:])
    dt_s = np.diff(t_s)
    keep = dt_s > 0
    return (0.5 * (t_s[:-1] + t_s[1:]))[keep], (dist_m[keep] / dt_s[keep]), "GPS positions"
