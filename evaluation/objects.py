"""Stop-sign and traffic-light detection against drawn boxes: the paper's section 4.4 step alone.

Truth lists every frame's signage boxes as drawn (`drive_id`, `frame`, `class`, `x0_px` ..
`y1_px`). Only frames the detector looked at count: inside a processed window and on its
every-Nth stride. A truth box is found when a detection of its class on that frame overlaps it
by `min_iou` (intersection over union). Recall is given per class and per box height, in pixels
at 1080 rows, since a 300x300 detector loses small boxes first.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, Final

HEIGHT_BINS_PX: Final = (0, 20, 40, 80)  # at 1080 rows: <20, 20-40, 40-80, >=80
BOX_COLUMNS: Final = ("drive_id", "frame", "class", "x0_px", "y0_px", "x1_px", "y1_px")

Box = tuple[float, float, float, float]


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x0, y0, x1, y1) boxes."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _bin(height_px: float) -> str:
    lower = [b for b in HEIGHT_BINS_PX if height_px >= b][-1]
    i = HEIGHT_BINS_PX.index(lower)
    return f">={lower}" if i == len(HEIGHT_BINS_PX) - 1 else f"{lower}-{HEIGHT_BINS_PX[i + 1]}"


def _box(row: Mapping[str, Any]) -> Box:
    return row["x0_px"], row["y0_px"], row["x1_px"], row["y1_px"]


def object_recall(truth: Iterable[Mapping[str, Any]], detected: Iterable[Mapping[str, Any]],
                  looked_at: Mapping[str, tuple[list[tuple[int, int]], int]],
                  height_of: Mapping[str, int], min_iou: float = 0.3) -> dict[str, Any]:
    """Per class: truth boxes on frames looked at, share found, and the same by height bin.

    `looked_at`: per drive, its processed (first, last) frame windows and the detector's stride;
    `height_of`: per drive, the scene frame height in pixels."""
    by_frame: dict[tuple[str, int, str], list[Box]] = {}
    for d in detected:
        by_frame.setdefault((d["drive_id"], int(d["frame"]), d["class"]), []).append(_box(d))
    counts: dict[str, dict[str, list[int]]] = {}
    for t in truth:
        windows, every_n = looked_at.get(t["drive_id"], ([], 1))
        frame = int(t["frame"])
        if frame % every_n or not any(a <= frame <= b for a, b in windows):
            continue
        box = _box(t)
        seen = by_frame.get((t["drive_id"], frame, t["class"]), [])
        found = any(iou(box, d) >= min_iou for d in seen)
        height = (box[3] - box[1]) * 1080.0 / height_of.get(t["drive_id"], 1080)
        per_class = counts.setdefault(t["class"], {})
        for key in ("all", _bin(height)):
            tally = per_class.setdefault(key, [0, 0])
            tally[0] += 1
            tally[1] += found
    return {cls: {key: {"n_boxes": n, "recall": hits / n}
                  for key, (n, hits) in sorted(bins.items())}
            for cls, bins in sorted(counts.items())}


def light_state_agreement(truth: Iterable[Mapping[str, Any]],
                          detected: Iterable[Mapping[str, Any]], height_of: Mapping[str, int],
                          min_height_px: float = 20.0, min_iou: float = 0.3,
                          at_rows: int | None = 1080) -> dict[str, Any]:
    """Detected traffic-light boxes that match a truth head (IoU >= min_iou) at least
    `min_height_px` tall (scaled to `at_rows` rows, so cohorts of any size compare; None: in the
    video's own pixels): how many, the share whose `light_state` is the truth's (`unknown`
    counts as wrong), the share read `unknown`, and truth -> read counts."""
    heads: dict[tuple[str, int], list[tuple[Box, str]]] = {}
    for t in truth:
        if t["class"] == "traffic light" and t.get("light_state"):
            scale = 1.0 if at_rows is None else at_rows / height_of.get(t["drive_id"], at_rows)
            if (t["y1_px"] - t["y0_px"]) * scale >= min_height_px:
                heads.setdefault((t["drive_id"], int(t["frame"])), []).append(
                    (_box(t), t["light_state"]))
    confusion: dict[str, dict[str, int]] = {}
    for d in detected:
        if d["class"] != "traffic light":
            continue
        candidates = heads.get((d["drive_id"], int(d["frame"])), [])
        best = max(candidates, key=lambda h: iou(h[0], _box(d)), default=None)
        if best is None or iou(best[0], _box(d)) < min_iou:
            continue
        read = d.get("light_state") or "unknown"
        row = confusion.setdefault(best[1], {})
        row[read] = row.get(read, 0) + 1
    n = sum(sum(r.values()) for r in confusion.values())
    agree = sum(r.get(state, 0) for state, r in confusion.items())
    unknown = sum(r.get("unknown", 0) for r in confusion.values())
    return {"n_boxes": n, "agreement": agree / n if n else None,
            "unknown": unknown / n if n else None, "confusion": confusion}


COUNTABLE_HEIGHT_PX: Final = 20.0  # at 1080 rows: smaller road users are not counted either side
COUNTABLE_SHARE: Final = 0.5  # of it showing (in the frame, not behind a building or a nearer car)
COUNTABLE_MIN_S: Final = 1 / 3  # shown this long in the window (10 frames at 30 fps)


def unique_vehicle_counts(truth: Iterable[Mapping[str, Any]],
                          tracks: Iterable[Mapping[str, Any]],
                          windows: Iterable[Mapping[str, Any]],
                          height_of: Mapping[str, int],
                          fps_of: Mapping[str, float]) -> dict[str, Any]:
    """Per usable visit window (`drive_id`, `visit_id`, `start_frame`, `end_frame`): the truth's
    distinct cars (`road_users` rows of kind car, at least COUNTABLE_HEIGHT_PX tall at 1080 rows
    with COUNTABLE_SHARE of it showing, where the truth says (`visible_share`), on
    COUNTABLE_MIN_S worth of frames of the window) against the vehicle tracks overlapping it
    that reach that height. Returns the share of visits within +-1, the mean absolute
    difference and the per-visit pairs."""
    frames_of: dict[tuple[str, str], list[int]] = {}
    for t in truth:
        scale = 1080.0 / height_of.get(t["drive_id"], 1080)
        if (t["kind"] == "car" and (t["y1_px"] - t["y0_px"]) * scale >= COUNTABLE_HEIGHT_PX
                and t.get("visible_share", 1.0) >= COUNTABLE_SHARE):
            frames_of.setdefault((t["drive_id"], t["user_id"]), []).append(int(t["frame"]))
    tracks = list(tracks)
    pairs = []
    for w in windows:
        drive, a, b = w["drive_id"], int(w["start_frame"]), int(w["end_frame"])
        least = max(1, round(COUNTABLE_MIN_S * fps_of.get(drive, 30.0)))
        n_truth = sum(1 for (d, _u), frames in frames_of.items() if d == drive
                      and sum(a <= f <= b for f in frames) >= least)
        scale = 1080.0 / height_of.get(drive, 1080)
        n_tracked = sum(1 for t in tracks if t["drive_id"] == drive and t["kind"] == "vehicle"
                        and t["last_frame"] >= a and t["first_frame"] <= b
                        and t["max_height_px"] * scale >= COUNTABLE_HEIGHT_PX)
        pairs.append({"visit_id": w["visit_id"], "drive_id": drive, "truth": n_truth,
                      "tracked": n_tracked})
    n = len(pairs)
    diffs = [abs(p["truth"] - p["tracked"]) for p in pairs]
    return {"n_visits": n, "within_one": sum(d <= 1 for d in diffs) / n if n else None,
            "mean_abs_diff": sum(diffs) / n if n else None, "visits": pairs}


def light_of_drives(drives: Iterable[Mapping[str, Any]]) -> dict[str, str]:
    """Per truth drive (`drive_id`, `lighting`, `glare`): its light, `day`, `dusk` or `night`,
    with ` + glare` where the sun's veil lay on the windscreen; drives of no known light left
    out."""
    return {d["drive_id"]: f"{d['lighting']}{' + glare' if (d['glare'] or 0) > 0 else ''}"
            for d in drives if d["lighting"]}


def counts_by_light(visits: Iterable[Mapping[str, Any]],
                    light_of: Mapping[str, str]) -> dict[str, dict[str, Any]]:
    """`unique_vehicle_counts`' per-visit pairs grouped by their drive's light: per light, the
    visits and the share within +-1 (drives without a light left out)."""
    groups: dict[str, list[int]] = {}
    for v in visits:
        if (light := light_of.get(v["drive_id"])) is not None:
            groups.setdefault(light, []).append(abs(v["truth"] - v["tracked"]))
    return {light: {"n_visits": len(d), "within_one": sum(x <= 1 for x in d) / len(d)}
            for light, d in sorted(groups.items())}
