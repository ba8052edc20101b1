"""What the explorer shows of one visit (or one whole drive), read through `warehouse.connect`.

Everything here is a query over the lake's tables and views; the explorer derives nothing that
the views do not already say (it only reshapes rows into arrays for logging).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drivelake.warehouse import Lake, connect, records


class ViewError(ValueError):
    """A visit or drive that cannot be shown; the message says which and why."""


@dataclass
class Window:
    """A span of one drive: scene frames first..last and the drive-clock times they cover."""

    participant_id: str
    drive_id: str
    first_frame: int
    last_frame: int
    start_s: float
    end_s: float
    visit_id: str | None = None


@dataclass
class ExplorerData:
    window: Window
    drive: dict[str, Any]
    summary: list[dict[str, Any]]  # visit_summary rows inside the window
    frames: dict[str, dict[str, np.ndarray]]  # camera -> frame, pts_s, segment, ts_s, ...
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


def visit_window(con, visit_id: str) -> Window:
    rows = records(con, """
        SELECT participant_id, drive_id, start_frame, end_frame, epoch(start_ts_utc) AS start_s,
               epoch(end_ts_utc) AS end_s, reason FROM visits WHERE visit_id = ?""", [visit_id])
    if not rows:
        raise ViewError(f"visit {visit_id!r} not in the lake (see: drivelake sql "
                        f"\"SELECT visit_id FROM visit_summary\")")
    r = rows[0]
    if r["start_frame"] is None:
        raise ViewError(f"visit {visit_id!r} has no window ({r['reason']}); try --drive")
    return Window(r["participant_id"], r["drive_id"], r["start_frame"], r["end_frame"],
                  r["start_s"], r["end_s"], visit_id)


def drive_window(con, drive_id: str) -> Window:
    rows = records(con, """
        SELECT participant_id, min(frame) AS first, max(frame) AS last,
               epoch(min(ts_utc)) AS start_s, epoch(max(ts_utc)) AS end_s
        FROM frames WHERE drive_id = ? AND camera = 'scene' GROUP BY 1""", [drive_id])
    if not rows:
        raise ViewError(f"drive {drive_id!r} has no scene frames in the lake")
    r = rows[0]
    return Window(r["participant_id"], drive_id, r["first"], r["last"], r["start_s"], r["end_s"])


QUERIES = {
    "objects": """SELECT frame, "class", score, x0_px, y0_px, x1_px, y1_px, light_state,
                         track_no FROM objects
                  WHERE drive_id = $d AND frame BETWEEN $a AND $b ORDER BY frame, det_no""",
    "stopline_peaks": """SELECT frame, row_px, angle_deg FROM stopline_peaks
                         WHERE drive_id = $d AND frame BETWEEN $a AND $b ORDER BY frame""",
    "crossings": """SELECT crossing_no, first_frame, last_frame, crossing_frame,
                           epoch(crossing_ts_utc) AS ts_s FROM stopline_crossings
                    WHERE drive_id = $d AND crossing_frame BETWEEN $a AND $b""",
    "motion": """SELECT frame, m1_smooth_px, m2_smooth_px FROM motion
                 WHERE drive_id = $d AND frame BETWEEN $a AND $b ORDER BY frame""",
    "turns": """SELECT turn_no, direction, start_frame, peak_frame, end_frame,
                       epoch(start_ts_utc) AS start_s, epoch(peak_ts_utc) AS peak_s,
                       epoch(end_ts_utc) AS end_s FROM turns
                WHERE drive_id = $d AND end_frame >= $a AND start_frame <= $b""",
    "halts": """SELECT halt_no, start_frame, end_frame, epoch(start_ts_utc) AS start_s,
                       epoch(end_ts_utc) AS end_s FROM halts
                WHERE drive_id = $d AND end_frame >= $a AND start_frame <= $b""",
    "headpose": """SELECT h.frame, epoch(c.ts_utc) AS ts_s, h.yaw_deg, h.pitch_deg, h.x0_px,
                          h.y0_px, h.x1_px, h.y1_px, h.face_found
                   FROM headpose h JOIN frames c ON c.drive_id = h.drive_id
                    AND c.camera = 'cabin' AND c.frame = h.frame
                   WHERE h.drive_id = $d AND epoch(c.ts_utc) BETWEEN $s AND $e ORDER BY h.frame""",
    "scans": """SELECT scan_id, direction, peak_frame, epoch(start_ts_utc) AS start_s,
                       epoch(peak_ts_utc) AS peak_s, epoch(end_ts_utc) AS end_s, peak_yaw_deg
                FROM head_scans WHERE drive_id = $d
                 AND epoch(peak_ts_utc) BETWEEN $s AND $e ORDER BY scan_id""",
    "sign_density": """SELECT d.frame, d."class", max(d.area_px) AS area_px
                       FROM int_sign_detections d JOIN visits v USING (visit_id)
                       WHERE v.drive_id = $d AND d.frame BETWEEN $a AND $b
                       GROUP BY ALL ORDER BY d.frame""",
    "vehicles": """SELECT frame, count(*) AS n FROM objects
                   WHERE drive_id = $d AND frame BETWEEN $a AND $b
                    AND "class" IN ('car', 'bus', 'truck', 'motorcycle')
                   GROUP BY frame ORDER BY frame""",
    "waypoints": """SELECT epoch(ts_utc) AS ts_s, lat_deg, lon_deg, flag, usable FROM waypoints
                    WHERE drive_id = $d AND lat_deg IS NOT NULL ORDER BY seq""",
    "track": """SELECT epoch(ts_utc) AS ts_s, lat_deg, lon_deg, track_part FROM int_track
                WHERE drive_id = $d ORDER BY ts_utc""",
    "positions": """SELECT frame, lat_deg, lon_deg FROM frame_positions
                    WHERE drive_id = $d AND frame BETWEEN $a AND $b AND lat_deg IS NOT NULL
                    ORDER BY frame""",
    "marks": """SELECT DISTINCT m.mark_id, m.lat_deg, m.lon_deg, m.label FROM marks m
                JOIN visits v USING (mark_id) WHERE v.drive_id = $d""",
}


def _frames(con, drive_id: str, camera: str, window: Window) -> dict[str, np.ndarray]:
    if camera == "scene":
        where, params = "frame BETWEEN ? AND ?", [window.first_frame, window.last_frame]
    else:
        where, params = "epoch(ts_utc) BETWEEN ? AND ?", [window.start_s, window.end_s]
    data = con.execute(f"""SELECT frame, pts_s, segment, epoch(ts_utc) AS ts_s, speed_mps, dist_m
                           FROM frames WHERE drive_id = ? AND camera = ? AND {where}
                           ORDER BY frame""", [drive_id, camera, *params]).fetchnumpy()
    out = {k: np.asarray(v) for k, v in data.items()}
    # the whole camera's container times and segments: frame numbers index these
    index = con.execute("""SELECT pts_s, segment FROM frames WHERE drive_id = ? AND camera = ?
                           ORDER BY frame""", [drive_id, camera]).fetchnumpy()
    out["all_pts_s"] = np.asarray(index["pts_s"], dtype=np.float64)
    out["all_segment"] = np.asarray(index["segment"], dtype=np.int64)
    return out


def load(lake: Lake, visit_id: str | None = None, drive_id: str | None = None) -> ExplorerData:
    """The rows behind one visit's window, or behind a whole drive (`drive_id`)."""
    con = connect(lake)
    window = drive_window(con, drive_id) if drive_id else visit_window(con, visit_id)
    [drive] = records(con, "SELECT * FROM drives WHERE drive_id = ?", [window.drive_id])
    summary = records(con, """
        SELECT s.*, epoch(s.entry_ts_utc) AS entry_s, epoch(s.exit_ts_utc) AS exit_s
        FROM visit_summary s JOIN visits v USING (visit_id)
        WHERE s.drive_id = ? AND (? IS NULL OR s.visit_id = ?)
        ORDER BY v.closest_frame""", [window.drive_id, visit_id if not drive_id else None,
                                      visit_id if not drive_id else None])
    frames = {cam: _frames(con, window.drive_id, cam, window) for cam in ("scene", "cabin")}
    named = {"d": window.drive_id, "a": window.first_frame, "b": window.last_frame,
             "s": window.start_s, "e": window.end_s}
    tables = {}
    for name, query in QUERIES.items():
        used = {k: v for k, v in named.items() if f"${k}" in query}
        tables[name] = records(con, query, used)
    return ExplorerData(window, drive, summary, frames, tables)
