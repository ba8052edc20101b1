"""`drivelake evaluate`: read estimates through `warehouse.connect`, match, measure, report.

Truth times missing from the truth file come from the lake's scene-frame clock at the annotated
frames. Entry distances are always the lake's odometer at the annotated and the estimated
frames, as the paper derived both from the one known speed: the error is where the bounds are,
not how far the odometer has drifted. Where the truth file gives its own `entry_dist_m` (a
precise odometer, or the simulator's), that drift is reported apart (`odometer_error_at_entry_m`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pyarrow as pa

from evaluation.measures import Pair, Visit, attach_scan_counts, match, measures
from evaluation.objects import object_recall
from evaluation.stoplines import stopline_measures
from evaluation.truth import (MANEUVERS, SIGNAGE, load_signage_boxes, load_stoplines, load_truth,
                              load_turns)
from evaluation.turns import turn_measures
from warehouse import Lake, connect, records

ESTIMATES = """
    SELECT s.visit_id, s.drive_id, s.mark_id, s.signage, s.maneuver, s.entry_frame,
           epoch(s.entry_ts_utc) AS entry_s, epoch(s.exit_ts_utc) AS exit_s,
           s.entry_dist_m, s.exit_dist_m, s.reason, v.start_frame, v.end_frame
    FROM visit_summary s JOIN visits v USING (visit_id)
"""

TRUTH = """
    SELECT t.drive_id, t.mark_id, t.signage, t.maneuver, t.entry_frame,
           coalesce({entry_ts}, epoch(fe.ts_utc)) AS entry_s,
           coalesce({exit_ts}, epoch(fx.ts_utc)) AS exit_s,
           fe.dist_m AS entry_dist_m, fx.dist_m AS exit_dist_m,
           {entry_dist} AS given_entry_dist_m
    FROM truth_visits t
    LEFT JOIN frames fe ON fe.drive_id = t.drive_id AND fe.camera = 'scene'
     AND fe.frame = t.entry_frame
    LEFT JOIN frames fx ON fx.drive_id = t.drive_id AND fx.camera = 'scene'
     AND fx.frame = t.exit_frame
"""


def _optional(table: pa.Table, column: str, as_epoch: bool) -> str:
    if column not in table.column_names:
        return "NULL"
    return f"epoch(t.{column}::TIMESTAMPTZ)" if as_epoch else f"t.{column}"


def _none_if_nan(value: Any) -> Any:
    return None if isinstance(value, float) and math.isnan(value) else value


def _visits(rows: list[dict[str, Any]], with_window: bool) -> list[Visit]:
    out = []
    for r in rows:
        r = {k: _none_if_nan(v) for k, v in r.items()}
        window = ((r["start_frame"], r["end_frame"])
                  if with_window and r.get("start_frame") is not None else None)
        out.append(Visit(r["drive_id"], r["mark_id"], r["signage"], r["maneuver"], r["entry_s"],
                         r["exit_s"], r["entry_dist_m"], r["exit_dist_m"], r.get("reason"),
                         r.get("visit_id"), window, r.get("entry_frame"),
                         r.get("given_entry_dist_m")))
    return out


def _processed(con, step: str) -> dict[str, list[tuple[int, int]]]:
    """Per drive `step` ran on: the visit windows it processed (every visit's, merged or not)."""
    windows: dict[str, list[tuple[int, int]]] = {}
    for drive_id, first, last in con.execute(
            "SELECT drive_id, start_frame, end_frame FROM ok_visits WHERE drive_id IN "
            "(SELECT drive_id FROM runs WHERE step = ? AND status = 'ok')", [step]).fetchall():
        windows.setdefault(drive_id, []).append((first, last))
    return windows


def _looked_at(con) -> dict[str, tuple[list[tuple[int, int]], int]]:
    """Per drive the detector ran on: its processed windows and its frame stride."""
    stride = dict(con.execute("SELECT drive_id, coalesce(max(every_n_frames), 1) FROM objects "
                              "GROUP BY drive_id").fetchall())
    return {d: (w, int(stride.get(d, 1))) for d, w in _processed(con, "objects").items()}


def evaluate(lake: Lake, truth_path: str | Path,
             params: str | Path | None = None) -> tuple[dict[str, Any], list[Pair]]:
    """The evaluation report (the --json document) and the matched pairs behind it."""
    truth = load_truth(truth_path)
    con = connect(lake, params=params)
    con.register("truth_visits", truth)
    truth_rows = records(con, TRUTH.format(
        entry_ts=_optional(truth, "entry_ts_utc", True), exit_ts=_optional(truth, "exit_ts_utc", True),
        entry_dist=_optional(truth, "entry_dist_m", False)))
    estimates = _visits(records(con, ESTIMATES), with_window=True)
    matching = match(_visits(truth_rows, with_window=False), estimates)
    window_s = con.execute("SELECT param('entry_window_s')").fetchone()[0]
    peaks: dict[str, list[float]] = {}
    for drive_id, peak_s in con.execute(
            "SELECT drive_id, epoch(peak_ts_utc) FROM head_scans").fetchall():
        peaks.setdefault(drive_id, []).append(peak_s)
    attach_scan_counts(matching.pairs, peaks, window_s)
    report = measures(matching.pairs)
    report["n_extra"] = len(matching.extra)
    report["extra_visits"] = [e.visit_id for e in matching.extra]
    report["missed_truth"] = [f"{p.truth.drive_id}/{p.truth.mark_id}" for p in matching.pairs
                              if p.estimate is None]
    report["by_signage"] = {s: measures([p for p in matching.pairs if p.truth.signage == s])
                            for s in SIGNAGE if any(p.truth.signage == s for p in matching.pairs)}
    report["by_maneuver"] = {m: measures([p for p in matching.pairs if p.truth.maneuver == m])
                             for m in MANEUVERS
                             if any(p.truth.maneuver == m for p in matching.pairs)}
    fps_of = dict(con.execute("SELECT drive_id, scene_fps FROM drives").fetchall())
    turns = load_turns(truth_path)
    if turns is not None:
        report["turns"] = turn_measures(
            turns.to_pylist(), records(con, "SELECT drive_id, direction, start_frame, peak_frame, "
                                            "end_frame, peak_height FROM turns"), fps_of)
    stoplines = load_stoplines(truth_path)
    if stoplines is not None:
        report["stoplines"] = stopline_measures(
            stoplines.to_pylist(),
            records(con, "SELECT drive_id, crossing_frame FROM stopline_crossings"), fps_of,
            processed=_processed(con, "stoplines"))
    boxes = load_signage_boxes(truth_path)
    if boxes is not None:
        report["objects"] = object_recall(
            boxes.to_pylist(), records(con, "SELECT drive_id, frame, \"class\", x0_px, y0_px, x1_px, "
                                            "y1_px FROM objects"),
            _looked_at(con), dict(con.execute("SELECT drive_id, scene_height_px FROM drives").fetchall()))
    report["truth_file"] = str(truth_path)
    return report, matching.pairs


def step_lines(report: dict[str, Any]) -> list[str]:
    """One line each for the optional per-step sections: turns, stop lines, signage objects."""
    lines = []
    if (t := report.get("turns")) is not None:
        lines.append(f"turns: {t['n_detected']}/{t['n_turns']} found, direction "
                     f"{_pct(t['direction_accuracy'])}, start/end error median "
                     f"{_num(t['start_error_s_median'])}/{_num(t['end_error_s_median'])} s; "
                     f"bends without a turn {_pct(t['bends_without_turn'])} of {t['n_bends']}; "
                     f"{t['turns_on_straights']} on straight road")
    if (s := report.get("stoplines")) is not None:
        lines.append(f"stop lines: {_pct(s['within_tolerance'])} of {s['n_visible']} visible within "
                     f"+-{s['tolerance_frames']} frames (errors {s['errors_frames']}); faint "
                     f"{s['faint_found']}/{s['n_faint']} found; {s['false_crossings']} false of "
                     f"{s['n_detected']} crossings; {s['n_not_processed']} lines outside the "
                     f"processed windows")
    for cls, bins in (report.get("objects") or {}).items():
        lines.append(f"{cls} boxes found: {_pct(bins['all']['recall'])} of {bins['all']['n_boxes']}; "
                     + ", ".join(f"{k} px {_pct(v['recall'])} of {v['n_boxes']}"
                                 for k, v in bins.items() if k != "all"))
    return lines


def _pct(share: float | None) -> str:
    return "n/a" if share is None else f"{100 * share:.0f}%"


def _num(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"
