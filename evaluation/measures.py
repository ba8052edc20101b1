"""The paper's section 5.1 measures over matched (truth, estimate) visit pairs.

Pure functions on plain records, so each is tested on hand-made pairs with exact answers.
A pair holds the truth row and the matched estimate (None for a missed visit). Entry errors
are estimate minus truth; their summaries use absolute values for the median and quartiles
(the paper's "median [IQR] error") and signed values for the RMSE.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

WITHIN_S: Final = 1.0
WITHIN_M: Final = 10.0
FAR_OFF_S: Final = 5.0
DICE_GOOD: Final = 0.75
DICE_BAD: Final = 0.5


@dataclass
class Visit:
    """One visit's bounds and labels: truth or estimate (times in Unix seconds)."""

    drive_id: str
    mark_id: str
    signage: str | None
    maneuver: str | None
    entry_s: float | None
    exit_s: float | None
    entry_dist_m: float | None
    exit_dist_m: float | None
    reason: str | None = None
    visit_id: str | None = None
    window: tuple[int, int] | None = None  # scene frames of the visit (estimates)
    entry_frame: int | None = None
    given_entry_dist_m: float | None = None  # truth: the truth file's own odometer at entry
    lighting: str | None = None  # truth: day, dusk or night, where the truth says

    @property
    def has_bounds(self) -> bool:
        return self.entry_s is not None and self.exit_s is not None


@dataclass
class Pair:
    truth: Visit
    estimate: Visit | None
    scans_truth_bounds: int | None = None
    scans_est_bounds: int | None = None
    scans_truth_window: int | None = None
    scans_est_window: int | None = None


@dataclass
class Matching:
    pairs: list[Pair]
    extra: list[Visit] = field(default_factory=list)


def match(truth: Sequence[Visit], estimates: Sequence[Visit]) -> Matching:
    """Each truth row to one estimate of the same drive and mark, each estimate used once.

    Among several passes of one mark, the visit whose window holds the truth entry frame wins,
    else the one whose window is nearest to it. Every unmatched estimate with a window (a
    plausible approach) is `extra`, on drives with truth rows or without: a visit the truth
    does not know is an error wherever it is. Pass only the estimates of the drives the truth
    covers where it covers part of a lake.
    """
    free = list(estimates)
    pairs = []
    for t in sorted(truth, key=lambda v: (v.drive_id, v.mark_id, v.entry_frame or 0)):
        options = [e for e in free if e.drive_id == t.drive_id and e.mark_id == t.mark_id]
        best = min(options, key=lambda e: _window_gap(e, t.entry_frame), default=None)
        if best is not None:
            free.remove(best)
        pairs.append(Pair(t, best))
    extra = [e for e in free if e.window is not None]
    return Matching(pairs, extra)


def _window_gap(estimate: Visit, frame: int | None) -> float:
    if estimate.window is None or frame is None:
        return float("inf")
    first, last = estimate.window
    return 0.0 if first <= frame <= last else float(min(abs(frame - first), abs(frame - last)))


def dice(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Overlap of two intervals: 2 |a & b| / (|a| + |b|); 0 for empty ones."""
    inter = max(0.0, min(a[1], b[1]) - max(a[0], b[0]))
    total = (a[1] - a[0]) + (b[1] - b[0])
    return 2 * inter / total if total > 0 else 0.0


def error_summary(errors: Iterable[float], within: float, within_key: str) -> dict[str, Any]:
    """Median and quartiles of |error|, RMSE of the error, share within `within`, > 5 off."""
    e = np.asarray(list(errors), dtype=float)
    if e.size == 0:
        return {"n": 0, "median": None, "q25": None, "q75": None, "rmse": None,
                within_key: None, "n_over_5": 0}
    a = np.abs(e)
    return {"n": int(e.size), "median": float(np.median(a)), "q25": float(np.percentile(a, 25)),
            "q75": float(np.percentile(a, 75)), "rmse": float(np.sqrt(np.mean(e ** 2))),
            within_key: float(np.mean(a <= within)), "n_over_5": int(np.sum(a > FAR_OFF_S))}


def dice_summary(values: Iterable[float]) -> dict[str, Any]:
    d = np.asarray(list(values), dtype=float)
    if d.size == 0:
        return {"n": 0, "median": None, "q25": None, "q75": None, "above_0_75": None,
                "n_below_0_5": 0}
    return {"n": int(d.size), "median": float(np.median(d)), "q25": float(np.percentile(d, 25)),
            "q75": float(np.percentile(d, 75)), "above_0_75": float(np.mean(d > DICE_GOOD)),
            "n_below_0_5": int(np.sum(d < DICE_BAD))}


def count_diff(pairs: Sequence[Pair], truth_key: str, est_key: str) -> dict[str, Any]:
    """How many visits with both bounds count a different number of scans."""
    both = [(getattr(p, truth_key), getattr(p, est_key)) for p in pairs
            if getattr(p, truth_key) is not None and getattr(p, est_key) is not None]
    n_diff = sum(1 for a, b in both if a != b)
    return {"n": len(both), "n_diff": n_diff, "frac_diff": n_diff / len(both) if both else None,
            "mean_abs_diff": float(np.mean([abs(a - b) for a, b in both])) if both else None}


MISSED: Final = "missed"


def _accuracy(pairs: Sequence[Pair], attr: str) -> tuple[float | None, dict[str, dict[str, int]]]:
    """Share of all truth visits labelled right, and the confusion table (truth -> estimate);
    a truth visit with no estimated visit is wrong and counted in the `missed` column."""
    confusion: dict[str, Counter] = {}
    for p in pairs:
        label = MISSED if p.estimate is None else str(getattr(p.estimate, attr))
        confusion.setdefault(getattr(p.truth, attr), Counter())[label] += 1
    right = sum(c[k] for k, c in confusion.items())
    return (right / len(pairs) if pairs else None,
            {k: dict(sorted(c.items())) for k, c in sorted(confusion.items())})


def spurious_bounds(pairs: Sequence[Pair], extra: Sequence[Visit] = ()) -> dict[str, int]:
    """Bounds estimated where the truth has none: on matched visits whose truth has no bounds
    (e.g. uncontrolled and straight), and on extra visits no truth row knows."""
    no_truth = [p for p in pairs if not p.truth.has_bounds]
    return {"n_truth_without_bounds": len(no_truth),
            "on_truth_without_bounds": sum(1 for p in no_truth
                                           if p.estimate is not None and p.estimate.has_bounds),
            "on_extra_visits": sum(1 for e in extra if e.has_bounds)}


def failures(pairs: Sequence[Pair]) -> dict[str, int]:
    """Truth visits without estimated bounds, by cause."""
    causes: Counter = Counter()
    for p in pairs:
        if p.estimate is None:
            causes["no visit (missed)"] += 1
        elif not p.estimate.has_bounds:
            causes[p.estimate.reason or "no bounds"] += 1
    return dict(sorted(causes.items()))


def measures(pairs: Sequence[Pair]) -> dict[str, Any]:
    """Every measure over `pairs` (one category or all)."""
    bounded = [p for p in pairs if p.estimate is not None and p.estimate.has_bounds
               and p.truth.has_bounds]
    signage_acc, signage_conf = _accuracy(pairs, "signage")
    maneuver_acc, maneuver_conf = _accuracy(pairs, "maneuver")
    dist_errors = [p.estimate.entry_dist_m - p.truth.entry_dist_m for p in bounded
                   if p.estimate.entry_dist_m is not None and p.truth.entry_dist_m is not None]
    return {
        "n_truth": len(pairs),
        "n_matched": sum(p.estimate is not None for p in pairs),
        "missed": sum(p.estimate is None for p in pairs),
        "n_with_bounds": len(bounded),
        "signage_accuracy": signage_acc,
        "signage_confusion": signage_conf,
        "maneuver_accuracy": maneuver_acc,
        "maneuver_confusion": maneuver_conf,
        "entry_time_error_s": error_summary(
            (p.estimate.entry_s - p.truth.entry_s for p in bounded), WITHIN_S, "within_1s"),
        "entry_distance_error_m": error_summary(dist_errors, WITHIN_M, "within_10m"),
        "odometer_error_at_entry_m": error_summary(
            (p.truth.entry_dist_m - p.truth.given_entry_dist_m for p in pairs
             if p.truth.entry_dist_m is not None and p.truth.given_entry_dist_m is not None),
            WITHIN_M, "within_10m"),
        "overlap_dice": dice_summary(
            dice((p.truth.entry_s, p.truth.exit_s), (p.estimate.entry_s, p.estimate.exit_s))
            for p in bounded),
        "scan_count_diff_bounds": count_diff(pairs, "scans_truth_bounds", "scans_est_bounds"),
        "scan_count_diff_window": count_diff(pairs, "scans_truth_window", "scans_est_window"),
        "failures": failures(pairs),
        "spurious_bounds": spurious_bounds(pairs),
    }


def scans_between(peaks_s: Sequence[float], start_s: float, end_s: float) -> int:
    return sum(1 for t in peaks_s if start_s <= t <= end_s)


def attach_scan_counts(pairs: Sequence[Pair], peaks_by_drive: dict[str, list[float]],
                       window_s: float) -> None:
    """Head scans (by peak time) inside truth and estimated bounds, and within +-window_s of
    each entry; None where that visit has no bounds."""
    for p in pairs:
        peaks = peaks_by_drive.get(p.truth.drive_id, [])
        t, e = p.truth, p.estimate
        if t.has_bounds:
            p.scans_truth_bounds = scans_between(peaks, t.entry_s, t.exit_s)
            p.scans_truth_window = scans_between(peaks, t.entry_s - window_s, t.entry_s + window_s)
        if e is not None and e.has_bounds:
            p.scans_est_bounds = scans_between(peaks, e.entry_s, e.exit_s)
            p.scans_est_window = scans_between(peaks, e.entry_s - window_s, e.entry_s + window_s)
