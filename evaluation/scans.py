"""Head scans against the truth scans: recall, precision and peak-magnitude error, per zone.

A truth scan is found by an estimated scan of the same drive and side whose span overlaps it
(each estimated scan used once, nearest peak first). Zones come from the truth visits' bounds,
the same for both sides, so the measure is the head pose's and not the bounds': the approach
(the 20 m of travel before entry), inside the bounds, and +-5 s around entry (section 5.1).
`processed` counts every truth scan whose peak the head-pose processor looked at.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

SCAN_COLUMNS: Final = ("drive_id", "direction", "start_frame", "peak_frame", "end_frame",
                       "peak_yaw_deg")
ZONES: Final = ("approach", "inside", "near_entry")


@dataclass(frozen=True)
class Scan:
    drive_id: str
    direction: str
    start_s: float
    peak_s: float
    end_s: float
    peak_yaw_deg: float


@dataclass(frozen=True)
class Zones:
    """One truth visit's zones in drive-clock seconds."""

    drive_id: str
    approach_s: float | None  # where the approach zone starts
    entry_s: float
    exit_s: float
    window_s: float

    def holds(self, zone: str, t_s: float) -> bool:
        if zone == "approach":
            return self.approach_s is not None and self.approach_s <= t_s < self.entry_s
        if zone == "inside":
            return self.entry_s <= t_s <= self.exit_s
        return abs(t_s - self.entry_s) <= self.window_s


def match_scans(truth: Sequence[Scan], estimates: Sequence[Scan]) -> dict[int, int]:
    """Truth index -> estimate index, one to one: same drive and side, overlapping spans."""
    candidates = sorted(
        (abs(e.peak_s - t.peak_s), i, j) for i, t in enumerate(truth)
        for j, e in enumerate(estimates)
        if e.drive_id == t.drive_id and e.direction == t.direction
        and e.start_s <= t.end_s and t.start_s <= e.end_s)
    pairs: dict[int, int] = {}
    used: set[int] = set()
    for _gap, i, j in candidates:
        if i not in pairs and j not in used:
            pairs[i] = j
            used.add(j)
    return pairs


def _in_zone(scan: Scan, zone: str, zones: Sequence[Zones]) -> bool:
    return any(z.drive_id == scan.drive_id and z.holds(zone, scan.peak_s) for z in zones)


def _counts(truth_idx: list[int], est_idx: list[int], pairs: dict[int, int],
            truth: Sequence[Scan], estimates: Sequence[Scan]) -> dict[str, Any]:
    found = [i for i in truth_idx if i in pairs]
    matched_est = set(pairs.values())
    correct = [j for j in est_idx if j in matched_est]
    err = [abs(estimates[pairs[i]].peak_yaw_deg) - abs(truth[i].peak_yaw_deg) for i in found]
    return {"n_truth": len(truth_idx), "n_estimated": len(est_idx),
            "recall": len(found) / len(truth_idx) if truth_idx else None,
            "precision": len(correct) / len(est_idx) if est_idx else None,
            "peak_error_deg_median_abs": float(np.median(np.abs(err))) if err else None,
            "peak_error_deg_mean": float(np.mean(err)) if err else None}


def scan_measures(truth: Sequence[Scan], estimates: Sequence[Scan], zones: Sequence[Zones],
                  looked_at: dict[str, list[tuple[float, float]]]) -> dict[str, Any]:
    """Recall, precision and peak error overall (truth scans the processor looked at) and per
    zone of the truth visits; `looked_at` holds each drive's processed cabin spans (seconds)."""
    pairs = match_scans(truth, estimates)
    seen = [i for i, t in enumerate(truth)
            if any(a <= t.peak_s <= b for a, b in looked_at.get(t.drive_id, []))]
    report = {"processed": _counts(seen, list(range(len(estimates))), pairs, truth, estimates),
              "n_truth_not_processed": len(truth) - len(seen)}
    for zone in ZONES:
        report[zone] = _counts([i for i in seen if _in_zone(truth[i], zone, zones)],
                               [j for j, e in enumerate(estimates) if _in_zone(e, zone, zones)],
                               pairs, truth, estimates)
    return report
