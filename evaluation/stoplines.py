"""Stop-line crossings against truth lines: the paper's section 4.2 step on its own.

Truth lists each painted line a drive crosses (`drive_id`, `crossing_frame`, and optionally its
`contrast`, 0..1 of fresh paint; 0 = none painted, skipped). A line is *visible* at
`min_contrast` or more; fainter ones
are reported apart, since the paper's height and prominence limits are meant to pass them by.
Each detected crossing goes to the nearest unclaimed truth line of its drive within
`match_window_s`; one with no line there is a false crossing (a crosswalk stripe, an arrow).
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping
from typing import Any, Final

STOPLINE_COLUMNS: Final = ("drive_id", "crossing_frame")


def _pair(lines: list[Mapping[str, Any]], crossings: list[int],
          window_frames: float) -> tuple[dict[int, int], int]:
    """Truth index -> detected frame, nearest pairs first; and the crossings left unpaired."""
    candidates = sorted(
        (abs(c - line["crossing_frame"]), i, j)
        for i, line in enumerate(lines) for j, c in enumerate(crossings)
        if abs(c - line["crossing_frame"]) <= window_frames)
    paired: dict[int, int] = {}
    used: set[int] = set()
    for _, i, j in candidates:
        if i not in paired and j not in used:
            paired[i] = crossings[j]
            used.add(j)
    return paired, len(crossings) - len(used)


def _contrast(line: Mapping[str, Any]) -> float:
    """A line's paint contrast; a line given without one counts as fully visible."""
    value = line.get("contrast")
    return 1.0 if value is None else float(value)


def stopline_measures(truth: Iterable[Mapping[str, Any]], detected: Iterable[Mapping[str, Any]],
                      fps_of: Mapping[str, float], tolerance_frames: int = 3,
                      min_contrast: float = 0.5, match_window_s: float = 2.0,
                      processed: Mapping[str, list[tuple[int, int]]] | None = None
                      ) -> dict[str, Any]:
    """Visible lines found within tolerance, faint lines found, and false crossings.

    `processed`: per drive, the frame windows the detector ran over; lines outside them (a
    drive that ends before its next mark is reached, say) are counted apart, not as missed."""
    lines: dict[str, list[Mapping[str, Any]]] = {}
    not_processed = 0
    for row in truth:
        if _contrast(row) <= 0:  # contrast 0: no line painted there
            continue
        frame = row["crossing_frame"]
        if processed is not None and not any(a <= frame <= b for a, b in
                                             processed.get(row["drive_id"], [])):
            not_processed += 1
            continue
        lines.setdefault(row["drive_id"], []).append(row)
    crossings: dict[str, list[int]] = {}
    for row in detected:
        crossings.setdefault(row["drive_id"], []).append(int(row["crossing_frame"]))
    n_visible = within = n_faint = faint_found = false = 0
    errors: list[int] = []
    for drive_id in sorted(set(lines) | set(crossings)):
        drive_lines = lines.get(drive_id, [])
        paired, unpaired = _pair(drive_lines, crossings.get(drive_id, []),
                                 match_window_s * fps_of.get(drive_id, 30.0))
        false += unpaired
        for i, line in enumerate(drive_lines):
            found = paired.get(i)
            if _contrast(line) < min_contrast:
                n_faint += 1
                faint_found += found is not None
                continue
            n_visible += 1
            if found is not None:
                errors.append(found - line["crossing_frame"])
                within += abs(found - line["crossing_frame"]) <= tolerance_frames
    n_detected = sum(len(c) for c in crossings.values())
    return {
        "n_visible": n_visible, "tolerance_frames": tolerance_frames,
        "within_tolerance": within / n_visible if n_visible else None,
        "error_frames_median": statistics.median(errors) if errors else None,
        "errors_frames": sorted(errors),
        "n_faint": n_faint, "faint_found": faint_found,
        "n_detected": n_detected, "false_crossings": false,
        "false_share": false / n_detected if n_detected else None,
        "n_not_processed": not_processed,
    }
