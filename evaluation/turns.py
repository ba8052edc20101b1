"""Turn detection against truth arcs: the paper's section 4.3 step on its own.

Truth lists every arc a drive enters: intersection turns (`kind` = turn) and road bends
(`kind` = bend) that a detector must not call turns. A detected turn belongs to the truth arc
whose span, widened by `margin_s`, holds its peak frame (the nearest arc centre if several);
a detected turn inside no arc is a false turn on a straight road. Arcs the drive ends in
(no end frame) are left out.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping
from typing import Any, Final

TURN_COLUMNS: Final = ("drive_id", "kind", "direction", "start_frame", "end_frame")


def _owner(arcs: list[Mapping[str, Any]], peak: int, margin: float) -> int | None:
    inside = [i for i, a in enumerate(arcs)
              if a["start_frame"] - margin <= peak <= a["end_frame"] + margin]
    if not inside:
        return None
    return min(inside,
               key=lambda i: abs((arcs[i]["start_frame"] + arcs[i]["end_frame"]) / 2 - peak))


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def turn_measures(truth: Iterable[Mapping[str, Any]], detected: Iterable[Mapping[str, Any]],
                  fps_of: Mapping[str, float], margin_s: float = 1.0) -> dict[str, Any]:
    """Direction accuracy and timing of truth turns, false turns on bends and straights."""
    arcs: dict[str, list[Mapping[str, Any]]] = {}
    for row in truth:
        if row["end_frame"] is not None:  # an arc the drive ends in cannot be judged
            arcs.setdefault(row["drive_id"], []).append(row)
    found: dict[tuple[str, int], list[Mapping[str, Any]]] = {}
    on_straight = 0
    for d in detected:
        drive_arcs = arcs.get(d["drive_id"], [])
        owner = _owner(drive_arcs, d["peak_frame"], margin_s * fps_of.get(d["drive_id"], 30.0))
        if owner is None:
            on_straight += 1
        else:
            found.setdefault((d["drive_id"], owner), []).append(d)
    n_turns = correct = 0
    start_err, end_err = [], []
    n_bends = bends_clean = 0
    for drive_id, drive_arcs in arcs.items():
        fps = fps_of.get(drive_id, 30.0)
        for i, arc in enumerate(drive_arcs):
            hits = found.get((drive_id, i), [])
            if arc["kind"] == "bend":
                n_bends += 1
                bends_clean += not hits
                continue
            n_turns += 1
            if not hits:
                continue
            best = max(hits, key=lambda h: h.get("peak_height") or 0.0)
            correct += best["direction"] == arc["direction"]
            start_err.append(abs(best["start_frame"] - arc["start_frame"]) / fps)
            end_err.append(abs(best["end_frame"] - arc["end_frame"]) / fps)
    return {
        "n_turns": n_turns, "n_detected": len(start_err),
        "direction_accuracy": correct / n_turns if n_turns else None,
        "start_error_s_median": _median(start_err), "end_error_s_median": _median(end_err),
        "n_bends": n_bends, "bends_without_turn": bends_clean / n_bends if n_bends else None,
        "turns_on_straights": on_straight,
    }
