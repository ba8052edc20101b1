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
from typing import Any, Final

import numpy as np
import pyarrow as pa

from drivelake.evaluation.headpose import headpose_measures
from drivelake.evaluation.measures import (
    Matching,
    Pair,
    Visit,
    attach_scan_counts,
    match,
    measures,
    spurious_bounds,
)
from drivelake.evaluation.objects import (
    counts_by_light,
    light_of_drives,
    light_state_agreement,
    object_recall,
    unique_vehicle_counts,
)
from drivelake.evaluation.scans import Scan, Zones, scan_measures
from drivelake.evaluation.stoplines import stopline_measures
from drivelake.evaluation.truth import (
    MANEUVERS,
    SIGNAGE,
    load_beside,
    load_drive_light,
    load_signage_boxes,
    load_stoplines,
    load_truth,
    load_turns,
)
from drivelake.evaluation.turns import turn_measures
from drivelake.warehouse import Lake, connect, records

ESTIMATES = """
    SELECT s.visit_id, s.drive_id, s.mark_id, s.signage, s.maneuver, s.entry_frame,
           epoch(s.entry_ts_utc) AS entry_s, epoch(s.exit_ts_utc) AS exit_s,
           s.entry_dist_m, s.exit_dist_m, s.reason, v.start_frame, v.end_frame
    FROM visit_summary s JOIN visits v USING (visit_id)
"""

TRUTH = """
    SELECT t.drive_id, t.mark_id, t.signage, t.maneuver, t.{entry} AS entry_frame,
           coalesce({entry_ts}, epoch(fe.ts_utc)) AS entry_s,
           coalesce({exit_ts}, epoch(fx.ts_utc)) AS exit_s,
           fe.dist_m AS entry_dist_m, fx.dist_m AS exit_dist_m,
           {entry_dist} AS given_entry_dist_m, {lighting} AS lighting
    FROM truth_visits t
    LEFT JOIN frames fe ON fe.drive_id = t.drive_id AND fe.camera = 'scene'
     AND fe.frame = t.{entry}
    LEFT JOIN frames fx ON fx.drive_id = t.drive_id AND fx.camera = 'scene'
     AND fx.frame = t.{exit}
"""
PHYSICAL: Final = ("physical_entry_frame", "physical_exit_frame")

# a truth head pose per cabin frame, beside what the processor gave (NULL: looked, no pose)
HEADPOSE = """
    SELECT t.yaw_deg AS true_yaw_deg, h.yaw_deg AS est_yaw_deg
    FROM truth_headpose t JOIN headpose h USING (drive_id, frame)
    WHERE t.yaw_deg IS NOT NULL
"""
HEADPOSE_UNSEEN = """
    SELECT count(*) FROM truth_headpose t
    WHERE t.drive_id IN (SELECT drive_id FROM runs WHERE step = 'headpose' AND status = 'ok')
      AND NOT EXISTS (SELECT 1 FROM headpose h WHERE h.drive_id = t.drive_id AND h.frame = t.frame)
"""
TRUTH_SCANS = """
    SELECT t.drive_id, t.direction, epoch(a.ts_utc) AS start_s, epoch(p.ts_utc) AS peak_s,
           epoch(b.ts_utc) AS end_s, t.peak_yaw_deg
    FROM truth_scans t
    LEFT JOIN frames a ON a.drive_id = t.drive_id AND a.camera = 'cabin' AND a.frame = t.start_frame
    LEFT JOIN frames p ON p.drive_id = t.drive_id AND p.camera = 'cabin' AND p.frame = t.peak_frame
    LEFT JOIN frames b ON b.drive_id = t.drive_id AND b.camera = 'cabin' AND b.frame = t.end_frame
"""
EST_SCANS = """
    SELECT drive_id, direction, epoch(start_ts_utc) AS start_s, epoch(peak_ts_utc) AS peak_s,
           epoch(end_ts_utc) AS end_s, peak_yaw_deg FROM head_scans
"""
# the cabin spans the head-pose processor looked at: runs of rows less than a second apart
LOOKED_AT_CABIN = """
    WITH h AS (
        SELECT h.drive_id, epoch(c.ts_utc) AS t_s FROM headpose h
        JOIN frames c ON c.drive_id = h.drive_id AND c.camera = 'cabin' AND c.frame = h.frame
    ), gaps AS (
        SELECT *, coalesce(t_s - lag(t_s) OVER (PARTITION BY drive_id ORDER BY t_s) > 1.0, true)
                  AS starts FROM h
    ), runs AS (
        SELECT *, sum(starts::INT) OVER (PARTITION BY drive_id ORDER BY t_s) AS run FROM gaps
    )
    SELECT drive_id, min(t_s), max(t_s) FROM runs GROUP BY drive_id, run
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
                         r.get("given_entry_dist_m"), r.get("lighting")))
    return out


def _processed(con, step: str) -> dict[str, list[tuple[int, int]]]:
    """Per drive `step` ran on: the visit windows it processed (every visit's, merged or not)."""
    windows: dict[str, list[tuple[int, int]]] = {}
    for drive_id, first, last in con.execute(
            "SELECT drive_id, start_frame, end_frame FROM int_ok_visits WHERE drive_id IN "
            "(SELECT drive_id FROM runs WHERE step = ? AND status = 'ok')", [step]).fetchall():
        windows.setdefault(drive_id, []).append((first, last))
    return windows


def _looked_at(con) -> dict[str, tuple[list[tuple[int, int]], int]]:
    """Per drive the detector ran on: its processed windows and its frame stride."""
    stride = dict(con.execute("SELECT drive_id, coalesce(max(every_n_frames), 1) FROM objects "
                              "GROUP BY drive_id").fetchall())
    return {d: (w, int(stride.get(d, 1))) for d, w in _processed(con, "objects").items()}


def _truth_visits(con, truth: pa.Table, entry: str, exit_col: str, given: bool) -> list[Visit]:
    """The truth visits with times and the lake's odometer at the given entry/exit columns;
    the truth file's own times and odometer are read only for the criteria bounds (`given`)."""
    return _visits(records(con, TRUTH.format(
        entry=entry, exit=exit_col,
        entry_ts=_optional(truth, "entry_ts_utc", True) if given else "NULL",
        exit_ts=_optional(truth, "exit_ts_utc", True) if given else "NULL",
        entry_dist=_optional(truth, "entry_dist_m", False) if given else "NULL",
        lighting=_optional(truth, "lighting", False))),
        with_window=False)


def _table1(matching: Matching, peaks: dict[str, list[float]], window_s: float) -> dict[str, Any]:
    """Every Table 1 measure over all truth visits of one truth set, overall and by category."""
    attach_scan_counts(matching.pairs, peaks, window_s)
    pairs = matching.pairs
    report = measures(pairs)
    report["spurious_bounds"] = spurious_bounds(pairs, matching.extra)
    report["n_extra"] = len(matching.extra)
    report["by_signage"] = {s: measures([p for p in pairs if p.truth.signage == s])
                            for s in SIGNAGE if any(p.truth.signage == s for p in pairs)}
    report["by_maneuver"] = {m: measures([p for p in pairs if p.truth.maneuver == m])
                             for m in MANEUVERS if any(p.truth.maneuver == m for p in pairs)}
    lights = sorted({p.truth.lighting for p in pairs if p.truth.lighting is not None})
    if lights:
        report["by_lighting"] = {k: measures([p for p in pairs if p.truth.lighting == k])
                                 for k in lights}
    return report


def _approach_starts(con, pairs: list[Pair], approach_m: float) -> dict[int, float | None]:
    """Per truth visit (by position): the drive-clock second where the lake's odometer is
    `approach_m` short of its entry; None before the drive's first frame."""
    drives = sorted({p.truth.drive_id for p in pairs if p.truth.has_bounds})
    tracks: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for drive_id in drives:
        rows = con.execute("SELECT dist_m, epoch(ts_utc) FROM frames WHERE drive_id = ? AND "
                           "camera = 'scene' AND dist_m IS NOT NULL ORDER BY frame",
                           [drive_id]).fetchnumpy()
        tracks[drive_id] = (np.asarray(rows["dist_m"], float),
                            np.asarray(rows[list(rows)[1]], float))
    starts: dict[int, float | None] = {}
    for k, p in enumerate(pairs):
        dist, t_s = tracks.get(p.truth.drive_id, (np.array([]), np.array([])))
        if p.truth.entry_dist_m is None or not dist.size:
            starts[k] = None
            continue
        target = p.truth.entry_dist_m - approach_m
        starts[k] = None if target < dist[0] else float(t_s[np.searchsorted(dist, target)])
    return starts


def _scans(con, pairs: list[Pair], scans: pa.Table) -> dict[str, Any]:
    con.register("truth_scans", scans)
    approach_m, window_s = con.execute(
        "SELECT param('approach_zone_m'), param('entry_window_s')").fetchall()[0]
    starts = _approach_starts(con, pairs, approach_m)
    zones = [Zones(p.truth.drive_id, starts[k], p.truth.entry_s, p.truth.exit_s, window_s)
             for k, p in enumerate(pairs) if p.truth.has_bounds]
    looked: dict[str, list[tuple[float, float]]] = {}
    for drive_id, a, b in con.execute(LOOKED_AT_CABIN).fetchall():
        looked.setdefault(drive_id, []).append((a, b))
    rows = records(con, TRUTH_SCANS)
    truth = [Scan(**r) for r in rows if None not in (r["start_s"], r["peak_s"], r["end_s"])]
    estimates = [Scan(**r) for r in records(con, EST_SCANS)]
    report = scan_measures(truth, estimates, zones, looked)
    report["n_truth_without_cabin_frames"] = len(rows) - len(truth)  # no cabin video in the lake
    return report


def _headpose(con, truth_headpose: pa.Table) -> dict[str, Any]:
    con.register("truth_headpose", truth_headpose)
    rows = con.execute(HEADPOSE).fetchnumpy()
    est = np.array([np.nan if v is None else v for v in rows["est_yaw_deg"]], dtype=float)
    return headpose_measures(np.asarray(rows["true_yaw_deg"], float), est,
                             con.execute(HEADPOSE_UNSEEN).fetchall()[0][0])


def evaluate(lake: Lake, truth_path: str | Path,
             params: str | Path | None = None) -> tuple[dict[str, Any], list[Pair]]:
    """The evaluation report (the --json document) and the matched pairs behind it.

    Every truth visit counts: a missed one is wrong in every accuracy and appears as `missed`.
    Where the truth gives physical bounds too (`physical_entry_frame`, `physical_exit_frame`),
    the same measures against them are under `physical`.
    """
    truth = load_truth(truth_path)
    con = connect(lake, params=params)
    con.register("truth_visits", truth)
    estimates = _visits(records(con, ESTIMATES), with_window=True)
    if "visit_id" in truth.column_names:  # a sample reviewed visit by visit (drivelake review)
        named = set(truth.column("visit_id").to_pylist())
        estimates = [e for e in estimates if e.visit_id in named]
    matching = match(_truth_visits(con, truth, "entry_frame", "exit_frame", True), estimates)
    window_s = con.execute("SELECT param('entry_window_s')").fetchall()[0][0]
    peaks: dict[str, list[float]] = {}
    for drive_id, peak_s in con.execute(
            "SELECT drive_id, epoch(peak_ts_utc) FROM head_scans").fetchall():
        peaks.setdefault(drive_id, []).append(peak_s)
    report = _table1(matching, peaks, window_s)
    truth_drives = {p.truth.drive_id for p in matching.pairs}
    report["extra_visits"] = [e.visit_id for e in matching.extra]
    report["n_extra_on_drives_without_truth"] = sum(
        1 for e in matching.extra if e.drive_id not in truth_drives)
    report["missed_truth"] = [f"{p.truth.drive_id}/{p.truth.mark_id}" for p in matching.pairs
                              if p.estimate is None]
    if set(PHYSICAL) <= set(truth.column_names):
        report["physical"] = _table1(
            match(_truth_visits(con, truth, *PHYSICAL, False), estimates), peaks, window_s)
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
        found = records(con, 'SELECT drive_id, frame, "class", x0_px, y0_px, x1_px, y1_px, '
                             "light_state FROM objects")
        heights = dict(con.execute("SELECT drive_id, scene_height_px FROM drives").fetchall())
        report["objects"] = object_recall(boxes.to_pylist(), found, _looked_at(con), heights)
        if "light_state" in boxes.column_names:
            report["light_state"] = light_state_agreement(boxes.to_pylist(), found, heights)
            report["light_state_native"] = light_state_agreement(boxes.to_pylist(), found,
                                                                 heights, at_rows=None)
    if (users := load_beside(truth_path, "road_users")) is not None:
        report["vehicle_counts"] = unique_vehicle_counts(
            users.to_pylist(), records(con, "SELECT * FROM object_tracks"),
            records(con, "SELECT drive_id, visit_id, start_frame, end_frame FROM int_ok_visits "
                         "WHERE drive_id IN (SELECT drive_id FROM runs WHERE step = 'objects' "
                         "AND status = 'ok')"),
            dict(con.execute("SELECT drive_id, scene_height_px FROM drives").fetchall()), fps_of)
        if (drives := load_drive_light(truth_path)) is not None:
            report["vehicle_counts"]["by_light"] = counts_by_light(
                report["vehicle_counts"]["visits"], light_of_drives(drives))
    if (truth_headpose := load_beside(truth_path, "headpose")) is not None:
        report["headpose"] = _headpose(con, truth_headpose)
    if (truth_scans := load_beside(truth_path, "scans")) is not None:
        report["scans"] = _scans(con, matching.pairs, truth_scans)
    report["truth_file"] = str(truth_path)
    return report, matching.pairs


TRUTH_NOTE: Final = (
    "truth: 'criteria' applies the paper's section 4.5 rules to the exact simulated geometry; "
    "'physical' is the front bumper over the stop line (or the crossing road's near curb) to the "
    "rear bumper past the far curb (or the turn's arc). Neither is a human annotation: the "
    "paper's row is three annotators marking real video, exit 'by best judgment'.")


def report_lines(report: dict[str, Any]) -> list[str]:
    """The evaluation as a person reads it: counts, Table 1 against each truth, then one line
    per step (turns, stop lines, objects, head pose, scans) and the failures."""
    from drivelake.evaluation.plots import table1_markdown

    lines = [f"{report['n_truth']} truth visits, {report['n_matched']} matched "
             f"({report['missed']} missed), {report['n_with_bounds']} with estimated bounds, "
             f"{report['n_extra']} extra visits ({report['n_extra_on_drives_without_truth']} on "
             f"drives without truth)"]
    for name, part in (("criteria", report), ("physical", report.get("physical"))):
        if part is None:
            continue
        sp = part["spurious_bounds"]
        lines += [f"Table 1 against the {name} truth:", table1_markdown(part).rstrip("\n"),
                  f"spurious bounds ({name}): {sp['on_truth_without_bounds']} of "
                  f"{sp['n_truth_without_bounds']} truth visits without bounds, "
                  f"{sp['on_extra_visits']} on extra visits"]
    lines.append(TRUTH_NOTE)
    for key, title in (("scan_count_diff_bounds", "inside the bounds"),
                       ("scan_count_diff_window", "within +-entry_window_s of entry")):
        if (d := report[key])["n"]:
            lines.append(f"head-scan counts {title}: differ on {d['n_diff']} of {d['n']} visits")
    lines += step_lines(report)
    lines += [f"failure: {cause}: {n}" for cause, n in report["failures"].items()]
    return lines


def step_lines(report: dict[str, Any]) -> list[str]:
    """One line each for the optional per-step sections: turns, stop lines, signage objects,
    head pose (one line overall, one with the bins) and scans per zone."""
    lines = []
    if (t := report.get("turns")) is not None:
        lines.append(f"turns: {t['n_detected']}/{t['n_turns']} found, direction "
                     f"{_pct(t['direction_accuracy'])}, start/end error median "
                     f"{_num(t['start_error_s_median'])}/{_num(t['end_error_s_median'])} s; "
                     f"bends without a turn {_pct(t['bends_without_turn'])} of {t['n_bends']}; "
                     f"{t['turns_on_straights']} on straight road")
    if (s := report.get("stoplines")) is not None:
        lines.append(f"stop lines: {_pct(s['within_tolerance'])} of {s['n_visible']} visible "
                     f"within +-{s['tolerance_frames']} frames (errors {s['errors_frames']}); "
                     f"faint {s['faint_found']}/{s['n_faint']} found; {s['false_crossings']} "
                     f"false of {s['n_detected']} crossings; {s['n_not_processed']} lines "
                     f"outside the processed windows")
    for cls, bins in (report.get("objects") or {}).items():
        lines.append(f"{cls} boxes found: {_pct(bins['all']['recall'])} of "
                     f"{bins['all']['n_boxes']}; "
                     + ", ".join(f"{k} px {_pct(v['recall'])} of {v['n_boxes']}"
                                 for k, v in bins.items() if k != "all"))
    if (vc := report.get("vehicle_counts")) is not None and vc["n_visits"]:
        lines.append(f"unique vehicles per visit (tracked vs truth): within +-1 on "
                     f"{_pct(vc['within_one'])} of {vc['n_visits']} visits, mean abs difference "
                     f"{_num(vc['mean_abs_diff'])}"
                     + "".join(f"; {light} {_pct(g['within_one'])} of {g['n_visits']}"
                               for light, g in vc.get("by_light", {}).items()))
    if (ls := report.get("light_state")) is not None and ls["n_boxes"]:
        native = report.get("light_state_native") or {"n_boxes": 0}
        lines.append(f"traffic-light state: {_pct(ls['agreement'])} of {ls['n_boxes']} detected "
                     f"heads >= 20 px at 1080 rows read as the truth, {_pct(ls['unknown'])} "
                     f"unknown ({_pct(native.get('agreement'))} of {native['n_boxes']} >= 20 px "
                     "in the video's own pixels); "
                     + ", ".join(f"{t} read {r}" for t, r in sorted(ls["confusion"].items())))
    if (h := report.get("headpose")) is not None:
        a = h["all"]
        lines.append(f"head pose: yaw MAE {_num(a['mae_deg'])} deg, RMSE {_num(a['rmse_deg'])} "
                     f"deg, pose on {_pct(a['with_pose'])} of {a['n_frames']} frames looked at")
        lines.append("head pose yaw MAE by true yaw (deg; share with a pose): " + ", ".join(
            f"{k} {_num(v['mae_deg'])} ({_pct(v['with_pose'])})"
            for k, v in h["by_yaw_bin"].items()))
    if (sc := report.get("scans")) is not None:
        lines.append("head scans vs truth: " + "; ".join(
            f"{zone} recall {_pct(sc[zone]['recall'])} of {sc[zone]['n_truth']}, precision "
            f"{_pct(sc[zone]['precision'])} of {sc[zone]['n_estimated']}, peak error median "
            f"|{_num(sc[zone]['peak_error_deg_median_abs'])}| deg (mean "
            f"{_num(sc[zone]['peak_error_deg_mean'])})"
            for zone in ("processed", "approach", "inside", "near_entry")))
    return lines


def _pct(share: float | None) -> str:
    return "n/a" if share is None else f"{100 * share:.0f}%"


def _num(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"
