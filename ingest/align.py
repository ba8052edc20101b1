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

Where the log carries a course over ground, its rate of change (`course_rate`) is a second
signal, tied to the video's `turn` measure (`ingest.motion_signal`) and pooled with the speed
pairing into one correlation (`align_pairings`: each pairing standardised on its own, so every
log sample weighs the same, and the significance counts the samples of both). A turn pins the
offset where the speed hardly changes. Measured on eight simulated 60 s city drives (1 Hz logs
with Doppler speed and a course of 1 deg noise, 6 trials each; `benchmarks.clock_alignment`):
placements accepted within 0.2 s went from 14 to 29 of 48, none accepted 1 s off.
A heading rate from the positions instead (2.5 m noise at 1 Hz) made the pooled placements
worse (0 of 48 accepted), so a log without a course is placed by its speed alone.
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
MIN_COURSE_SPEED_MPS: Final = 2.0  # a logged course below this speed says little
MAX_LATERAL_MPS2: Final = 8.0  # no car turns harder: a faster heading change is a glitch


@dataclass(frozen=True)
class Alignment:
    """`log_time = offset_s + video pts`; `ok` when the peak is strong and unambiguous."""

    offset_s: float
    peak_r: float
    spread_s: float  # how far the offset may be off (see the module docstring)
    n_samples: int
    overlap_share: float
    follows: str = "log speed"  # what of the log the image motion was matched to

    @property
    def ok(self) -> bool:
        return self.peak_r >= MIN_PEAK_R and self.spread_s <= MAX_SPREAD_S

    def evidence(self) -> str:
        return (f"{self.follows} vs image motion: r = {self.peak_r:.2f} over {self.n_samples} "
                f"log samples, offsets within +-{self.spread_s:.2f} s fit as well, "
                f"{self.overlap_share:.0%} of the video inside the log")


@dataclass(frozen=True)
class Pairing:
    """A per-frame image motion measure and the logged quantity it grows with."""

    video_t_s: np.ndarray  # the video times the motion values describe
    motion: np.ndarray
    log_t_s: np.ndarray
    log_values: np.ndarray


def box_smoothed(t_s: np.ndarray, values: np.ndarray,
              window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Finite samples of a per-frame signal, box-smoothed over `window_s` of time."""
    ok = np.isfinite(t_s) & np.isfinite(values)
    t_s, values = t_s[ok], values[ok]
    lo = np.searchsorted(t_s, t_s - window_s / 2)
    hi = np.searchsorted(t_s, t_s + window_s / 2, side="right")
    cum = np.concatenate([[0.0], np.cumsum(values)])
    return t_s, (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)


def _prepared(pairing: Pairing) -> Pairing | None:
    """The pairing with finite log samples only and its motion smoothed to the log's rate
    (see the module docstring); None where too little is left to score."""
    keep = np.isfinite(pairing.log_t_s) & np.isfinite(pairing.log_values)
    log_t = np.asarray(pairing.log_t_s, float)[keep]
    log_v = np.asarray(pairing.log_values, float)[keep]
    video_t = np.asarray(pairing.video_t_s, float)
    if len(log_t) < MIN_SAMPLES or not np.isfinite(video_t).any():
        return None
    duration_s = float(np.nanmax(video_t) - np.nanmin(video_t))
    window_s = max(MIN_SMOOTH_S, min(SMOOTH_LOG_INTERVALS * float(np.median(np.diff(log_t))),
                                     MAX_SMOOTH_SHARE * duration_s))
    t, m = box_smoothed(video_t, np.asarray(pairing.motion, float), window_s)
    return Pairing(t, m, log_t, log_v) if len(t) >= 2 else None


class _Scorer:
    """Pearson r of the logged values against the video's motion read at the log times, pooled
    over the pairings (each standardised on its own, so each log sample weighs the same)."""

    def __init__(self, pairings: list[Pairing]):
        self.pairings = pairings
        self.t = pairings[0].video_t_s
        self.log_t = pairings[0].log_t_s  # the first pairing's log bounds the overlap
        self.duration_s = float(self.t[-1] - self.t[0])
        self.n_log = sum(len(p.log_t_s) for p in pairings)

    def _one(self, p: Pairing, offset_s: float,
             weights: np.ndarray | None) -> tuple[float, float, int]:
        """(r, summed weight, samples) of one pairing at `offset_s`."""
        lo, hi = np.searchsorted(p.log_t_s, [offset_s + p.video_t_s[0],
                                             offset_s + p.video_t_s[-1]])
        w = np.ones(hi - lo) if weights is None else weights[lo:hi]
        if hi - lo < MIN_SAMPLES or w.sum() <= 0:
            return np.nan, 0.0, hi - lo
        a = np.interp(p.log_t_s[lo:hi] - offset_s, p.video_t_s, p.motion)
        b = p.log_values[lo:hi]
        a, b = a - np.average(a, weights=w), b - np.average(b, weights=w)
        denom = np.sqrt((w * a * a).sum() * (w * b * b).sum())
        return (float((w * a * b).sum() / denom) if denom > 0 else np.nan), float(w.sum()), hi - lo

    def __call__(self, offset_s: float,
                 weights: np.ndarray | None = None) -> tuple[float, float, int]:
        """(r, share of the video inside the log, log samples used) with the video starting
        at `offset_s`; `weights` (one per log sample, the pairings' in turn) give a bootstrap
        resample's counts."""
        start, end = offset_s + self.t[0], offset_s + self.t[-1]
        share = (min(end, self.log_t[-1]) - max(start, self.log_t[0])) / max(self.duration_s, 1e-9)
        if share < MIN_OVERLAP_SHARE:
            return np.nan, max(0.0, share), 0
        parts = np.split(weights, np.cumsum([len(p.log_t_s) for p in self.pairings])[:-1]) \
            if weights is not None else [None] * len(self.pairings)
        scored = [self._one(p, offset_s, w) for p, w in zip(self.pairings, parts, strict=True)]
        n = sum(k for _, _, k in scored)
        if any(np.isnan(r) for r, _, _ in scored):
            return np.nan, min(1.0, share), n
        r = sum(r * w for r, w, _ in scored) / sum(w for _, w, _ in scored)
        return float(r), min(1.0, share), n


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
    n = scorer.n_log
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


def align_pairings(pairings: list[Pairing], follows: str = "log speed") -> Alignment | None:
    """The offset of video time in the log's time (`log_t = video_t + offset_s`) at which the
    pairings' motion follows their logged values best, together; None where they cannot
    overlap enough to tell."""
    prepared = [_prepared(p) for p in pairings]
    if not prepared or any(p is None for p in prepared):
        return None
    scorer = _Scorer(prepared)
    t, log_t = scorer.t, scorer.log_t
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
    return Alignment(offset_s, peak_r, spread_s, int(n), float(share), follows)


def align_video_to_log(motion_t_s: np.ndarray, motion: np.ndarray, log_t_s: np.ndarray,
                       log_speed_mps: np.ndarray) -> Alignment | None:
    """`align_pairings` of one image motion measure against the log's speed. `motion_t_s`
    are the video times the motion values describe (`MotionSignal.times_s`)."""
    return align_pairings([Pairing(motion_t_s, motion, log_t_s, log_speed_mps)])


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


def course_rate(t_s: np.ndarray, course_deg: np.ndarray,
                speed_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, heading rates in deg/s, clockwise +) from a logged course: the wrapped change
    between neighbouring fixes over the time between them, at the time between them. Only
    fixes at `MIN_COURSE_SPEED_MPS` or more count (a receiver's course of a standing car is
    noise, or held), and a change faster than `MAX_LATERAL_MPS2` allows at the speed driven
    is a glitch: dropped."""
    t_s, course_deg, speed_mps = (np.asarray(a, float) for a in (t_s, course_deg, speed_mps))
    keep = np.isfinite(t_s) & np.isfinite(course_deg) & (speed_mps >= MIN_COURSE_SPEED_MPS)
    t, course, speed = t_s[keep], course_deg[keep], speed_mps[keep]
    dt_s = np.diff(t)
    turned_deg = (np.diff(course) + 180.0) % 360.0 - 180.0
    ok = dt_s > 0
    rate = np.where(ok, turned_deg / np.where(ok, dt_s, 1.0), np.nan)
    fastest = np.degrees(MAX_LATERAL_MPS2 / np.maximum(speed[:-1], speed[1:]))
    ok &= np.abs(rate) <= fastest
    return (0.5 * (t[:-1] + t[1:]))[ok], rate[ok]
