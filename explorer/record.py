"""Log one visit (or a decimated drive) into a Rerun recording, the way the algorithms saw it.

Timelines: `ts_utc` (the drive clock) and `scene_frame` / `cabin_frame`. Videos are the
window's H.264 clip (explorer/clip.py: packets copied where it can) as `AssetVideo`, with one
`VideoFrameReference` per frame; boxes, the stop-line ROI and peak row, and the head box sit on
the videos; signals are logged in bulk with `send_columns`; events are one text-log row each;
the map (local metres, north up, no web tiles) holds waypoints, the cleaned track, the mark,
entry/exit and the car at each frame; a text panel holds the visit_summary rows.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

import numpy as np
import rerun as rr
from pyproj import Transformer

from drivelake.explorer.blueprint import blueprint
from drivelake.explorer.clip import cut
from drivelake.explorer.data import ExplorerData
from drivelake.ingest.profile import load_profile

APP_ID: Final = "drivelake"
MAX_DRIVE_FRAMES: Final = 1800  # a whole drive is decimated to at most this many frames
CLASS_COLOURS: Final = {"stop sign": (230, 40, 40), "traffic light": (250, 200, 0),
                        "person": (60, 160, 255), "car": (80, 220, 120), "bus": (80, 220, 120),
                        "truck": (80, 220, 120), "motorcycle": (80, 220, 120),
                        "bicycle": (60, 160, 255)}


def _times(frames: dict[str, np.ndarray], idx: np.ndarray, camera: str) -> list[rr.TimeColumn]:
    pos = np.searchsorted(frames["frame"], idx)
    return [rr.TimeColumn("ts_utc", timestamp=frames["ts_s"][pos]),
            rr.TimeColumn(f"{camera}_frame", sequence=idx)]


def _video(rec: rr.RecordingStream, data: ExplorerData, camera: str, every_n: int) -> np.ndarray:
    """Log the camera's clip; returns the source frame numbers it holds."""
    f = data.frames[camera]
    if not len(f["frame"]):
        return np.empty(0, np.int64)
    files = list(data.drive[f"{camera}_files"])
    clip = cut(files, f["all_pts_s"], f["all_segment"], int(f["frame"][0]), int(f["frame"][-1]),
               float(data.drive[f"{camera}_fps"]), every_n)
    asset = rr.AssetVideo(contents=clip.mp4, media_type="video/mp4")
    rec.log(f"{camera}/video", asset, static=True)
    pts_ns = asset.read_frame_timestamps_nanos()
    n = min(len(pts_ns), len(clip.frames))
    inside = (clip.frames[:n] >= f["frame"][0]) & (clip.frames[:n] <= f["frame"][-1])
    shown = clip.frames[:n][inside]  # a copied clip starts at the keyframe before the window
    rec.send_columns(f"{camera}/video", indexes=_times(f, shown, camera),
                     columns=rr.VideoFrameReference.columns_nanos(pts_ns[:n][inside]))
    return shown


def _per_frame_boxes(rec: rr.RecordingStream, path: str, shown: np.ndarray,
                     rows: list[dict[str, Any]], frames: dict[str, np.ndarray], camera: str,
                     label: Callable[[dict[str, Any]], str],
                     colour: Callable[[dict[str, Any]], tuple[int, int, int]]) -> None:
    """Boxes per shown frame in one batch (empty frames clear the previous frame's boxes)."""
    by_frame: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        by_frame.setdefault(int(r["frame"]), []).append(r)
    ordered = [by_frame.get(int(k), []) for k in shown]
    flat = [r for group in ordered for r in group]
    if not len(shown):
        return
    centers = [((r["x0_px"] + r["x1_px"]) / 2, (r["y0_px"] + r["y1_px"]) / 2) for r in flat]
    halves = [((r["x1_px"] - r["x0_px"]) / 2, (r["y1_px"] - r["y0_px"]) / 2) for r in flat]
    columns = rr.Boxes2D.columns(centers=np.asarray(centers, np.float32).reshape(-1, 2),
                                 half_sizes=np.asarray(halves, np.float32).reshape(-1, 2),
                                 labels=[label(r) for r in flat],
                                 colors=np.asarray([colour(r) for r in flat],
                                                   np.uint8).reshape(-1, 3))
    rec.send_columns(path, indexes=_times(frames, shown, camera),
                     columns=columns.partition([len(g) for g in ordered]))


def _scalars(rec: rr.RecordingStream, path: str, ts_s: np.ndarray, values: np.ndarray) -> None:
    ok = np.isfinite(values.astype(np.float64)) & np.isfinite(ts_s.astype(np.float64))
    if ok.any():
        rec.send_columns(path, indexes=[rr.TimeColumn("ts_utc", timestamp=ts_s[ok])],
                         columns=rr.Scalars.columns(scalars=values[ok].astype(np.float64)))


def object_label(row: dict[str, Any]) -> str:
    """`car #3 0.81`: class, track (where tracked), the lamp's state for lights, score."""
    parts = [row["class"]]
    if row.get("track_no") is not None:
        parts.append(f"#{row['track_no']}")
    if row.get("light_state"):
        parts.append(row["light_state"])
    return " ".join([*parts, f"{row['score']:.2f}"])


def _scene_overlays(rec: rr.RecordingStream, data: ExplorerData, shown: np.ndarray) -> None:
    f = data.frames["scene"]
    _per_frame_boxes(rec, "scene/video/objects", shown, data.tables["objects"], f, "scene",
                     object_label, lambda r: CLASS_COLOURS.get(r["class"], (200, 200, 200)))
    scene = load_profile(data.drive["profile_file"]).camera("scene")
    if scene.stopline_box_px is not None:
        x0, y0, x1, y1 = scene.box("stopline", "scene", data.drive["scene_width_px"],
                                   data.drive["scene_height_px"])
        rec.log("scene/video/stopline_roi", rr.Boxes2D(array=[x0, y0, x1 - x0, y1 - y0],
                                                       array_format=rr.Box2DFormat.XYWH,
                                                       labels="stop-line ROI",
                                                       colors=(0, 200, 255)), static=True)
        live = {k for c in data.tables["crossings"]
                for k in range(c["first_frame"], c["last_frame"] + 1)}
        peaks = {int(p["frame"]): p for p in data.tables["stopline_peaks"] if p["frame"] in live}
        if len(shown) and peaks:
            ordered = [[[x0, y0 + peaks[int(k)]["row_px"]], [x1, y0 + peaks[int(k)]["row_px"]]]
                       if int(k) in peaks else None for k in shown]
            flat = [s for s in ordered if s is not None]
            cols = rr.LineStrips2D.columns(strips=flat, colors=[(255, 60, 200)] * len(flat))
            rec.send_columns("scene/video/stopline_peak", indexes=_times(f, shown, "scene"),
                             columns=cols.partition([1 if s is not None else 0 for s in ordered]))


def _cabin_overlays(rec: rr.RecordingStream, data: ExplorerData, shown: np.ndarray) -> None:
    _per_frame_boxes(rec, "cabin/video/head", shown, data.tables["headpose"],
                     data.frames["cabin"], "cabin",
                     lambda r: f"yaw {r['yaw_deg']:+.0f}°"
                     + ("" if r["face_found"] else " (carried)"),
                     lambda r: (80, 220, 120) if r["face_found"] else (250, 170, 40))


def _signals(rec: rr.RecordingStream, data: ExplorerData, threshold_deg: float) -> None:
    f = data.frames["scene"]
    _scalars(rec, "signals/speed/speed_mps", f["ts_s"], f["speed_mps"])
    _scalars(rec, "signals/distance/dist_m", f["ts_s"], f["dist_m"])
    ts_of = dict(zip(f["frame"].tolist(), f["ts_s"].tolist(), strict=True))

    def series(rows, key, path, frame_key="frame"):
        rows = [r for r in rows if r[frame_key] in ts_of and r[key] is not None]
        if rows:
            _scalars(rec, path, np.array([ts_of[r[frame_key]] for r in rows]),
                     np.array([float(r[key]) for r in rows]))

    series(data.tables["motion"], "m1_smooth_px", "signals/motion/m1_px")
    series(data.tables["motion"], "m2_smooth_px", "signals/motion/m2_px")
    for cls, name in (("stop sign", "stop_sign"), ("traffic light", "traffic_light")):
        series([r for r in data.tables["sign_density"] if r["class"] == cls], "area_px",
               f"signals/signage/{name}_area_px")
    series(data.tables["vehicles"], "n", "signals/vehicles/count")
    hp = data.tables["headpose"]
    if hp:
        _scalars(rec, "signals/yaw/yaw_deg", np.array([r["ts_s"] for r in hp]),
                 np.array([r["yaw_deg"] for r in hp], dtype=np.float64))
        ends = np.array([data.window.start_s, data.window.end_s])
        for sign, name in ((1, "plus"), (-1, "minus")):
            _scalars(rec, f"signals/yaw/threshold_{name}", ends, np.full(2, sign * threshold_deg))
    scans = data.tables["scans"]
    if scans:
        rec.log("signals/yaw/scan_peaks", rr.SeriesPoints(colors=(230, 40, 40), markers="circle",
                                                          marker_sizes=6.0), static=True)
        _scalars(rec, "signals/yaw/scan_peaks", np.array([s["peak_s"] for s in scans]),
                 np.array([s["peak_yaw_deg"] for s in scans], dtype=np.float64))
    for turn in data.tables["turns"]:
        if turn["peak_frame"] in ts_of:
            rec.set_time("ts_utc", timestamp=ts_of[turn["peak_frame"]])
            rec.log("signals/motion/turn_peaks", rr.Scalars(0.0))


def events(data: ExplorerData) -> list[tuple[float, str, str]]:
    """(time, kind, text) of every event the views report inside the window."""
    out: list[tuple[float, str, str]] = []
    for s in data.summary:
        if s["entry_s"] is not None:
            out.append((s["entry_s"], "entry", f"{s['visit_id']}: entry ({s['entry_rule']})"))
        if s["exit_s"] is not None:
            out.append((s["exit_s"], "exit", f"{s['visit_id']}: exit ({s['exit_rule']})"))
    for h in data.tables["halts"]:
        out.append((h["start_s"], "halt", f"halt {h['halt_no']} starts"))
        out.append((h["end_s"], "halt", f"halt {h['halt_no']} ends"))
    for c in data.tables["crossings"]:
        out.append((c["ts_s"], "crossing", f"stop-line crossing {c['crossing_no']}"))
    for t in data.tables["turns"]:
        for key in ("start", "peak", "end"):
            out.append((t[f"{key}_s"], "turn", f"{t['direction']} turn {t['turn_no']} {key}"))
    for s in data.tables["scans"]:
        out.append((s["peak_s"], "scan", f"scan {s['scan_id']} {s['direction']} peak "
                                         f"{s['peak_yaw_deg']:+.0f}°"))
    lo, hi = data.window.start_s, data.window.end_s
    return sorted(e for e in out if e[0] is not None and lo <= e[0] <= hi)


def _events(rec: rr.RecordingStream, data: ExplorerData) -> int:
    rows = events(data)
    if rows:
        rec.send_columns("events",
                         indexes=[rr.TimeColumn("ts_utc", timestamp=[r[0] for r in rows])],
                         columns=rr.TextLog.columns(text=[r[2] for r in rows],
                                                    level=[r[1].upper() for r in rows]))
    return len(rows)


def _summary_text(data: ExplorerData) -> str:
    keys = ("visit_id", "signage", "maneuver", "entry_frame", "entry_rule", "exit_frame",
            "exit_rule", "time_inside_s", "dist_inside_m", "n_halts", "scans_approach",
            "scans_inside", "scans_near_entry", "max_yaw_near_entry_deg", "scans_missing",
            "reason")
    parts = [f"# {data.window.visit_id or data.window.drive_id}"]
    for row in data.summary:
        parts.append("\n".join(f"- **{k}**: {row.get(k)}" for k in keys))
    return "\n\n".join(parts) if data.summary else parts[0] + "\n\nno visits in this window"


def _local_m(data: ExplorerData) -> Transformer | None:
    """lon/lat -> east/north metres from the visit's mark (else the track's first fix)."""
    centre = data.tables["marks"] or data.tables["track"] or data.tables["waypoints"]
    if not centre:
        return None
    lat0, lon0 = centre[0]["lat_deg"], centre[0]["lon_deg"]
    return Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m",
        always_xy=True)


def _xy(to_m: Transformer, rows: list[dict[str, Any]]) -> np.ndarray:
    """Image coordinates of the map view: x east, y south (metres), so north is up."""
    east, north = to_m.transform([r["lon_deg"] for r in rows], [r["lat_deg"] for r in rows])
    return np.column_stack([east, -np.asarray(north)]).reshape(-1, 2)


def _map(rec: rr.RecordingStream, data: ExplorerData) -> None:
    """Waypoints, cleaned track, marks, entry/exit and the car at each scene frame, in local
    metres: no web tiles (a tile server would learn where the participant drove)."""
    to_m = _local_m(data)
    if to_m is None:
        return
    wp = data.tables["waypoints"]
    if wp:
        rec.log("map/waypoints", rr.Points2D(
            _xy(to_m, wp), radii=rr.Radius.ui_points(3.0),
            colors=[(60, 120, 255) if w["usable"] else (255, 60, 60) for w in wp]), static=True)
    parts: dict[int, list[dict[str, Any]]] = {}  # a home zone splits the track (track_part)
    for t in data.tables["track"]:
        parts.setdefault(t["track_part"], []).append(t)
    strips = [_xy(to_m, p) for p in parts.values() if len(p) > 1]
    if strips:
        rec.log("map/track", rr.LineStrips2D(strips, colors=(40, 40, 40),
                                             radii=rr.Radius.ui_points(2.0)), static=True)
    if data.tables["marks"]:
        rec.log("map/marks", rr.Points2D(_xy(to_m, data.tables["marks"]),
                                         radii=rr.Radius.ui_points(9.0), colors=(250, 170, 0),
                                         labels=[m["mark_id"] for m in data.tables["marks"]]),
                static=True)
    at = {p["frame"]: p for p in data.tables["positions"]}
    for kind, colour in (("entry", (0, 190, 0)), ("exit", (200, 0, 200))):
        points = [at[s[f"{kind}_frame"]] for s in data.summary if s[f"{kind}_frame"] in at]
        if points:
            rec.log(f"map/{kind}", rr.Points2D(_xy(to_m, points), colors=colour, labels=kind,
                                               radii=rr.Radius.ui_points(7.0)), static=True)
    f = data.frames["scene"]
    ego = [at[k] for k in f["frame"].tolist() if k in at]
    if ego:
        frames = np.array([p["frame"] for p in ego])
        rec.send_columns("map/car", indexes=_times(f, frames, "scene"),
                         columns=rr.Points2D.columns(positions=_xy(to_m, ego),
                                                     radii=[rr.Radius.ui_points(6.0)] * len(ego)))


def write_recording(data: ExplorerData, out: str | Path, threshold_deg: float = 20.0) -> dict:
    """Write the .rrd; returns counts of what was logged (for tests and the CLI)."""
    rec = rr.RecordingStream(APP_ID, recording_id=data.window.visit_id or data.window.drive_id)
    rec.save(str(out), default_blueprint=blueprint(data))
    n_scene = len(data.frames["scene"]["frame"])
    every_n = 1 if data.window.visit_id else max(1, -(-n_scene // MAX_DRIVE_FRAMES))
    shown = {cam: _video(rec, data, cam, every_n) for cam in ("scene", "cabin")}
    _scene_overlays(rec, data, shown["scene"])
    _cabin_overlays(rec, data, shown["cabin"])
    _signals(rec, data, threshold_deg)
    n_events = _events(rec, data)
    rec.log("summary", rr.TextDocument(_summary_text(data), media_type=rr.MediaType.MARKDOWN),
            static=True)
    _map(rec, data)
    rec.flush()
    rec.disconnect()
    shown_scene = set(shown["scene"].tolist())
    return {"scene_frames": len(shown["scene"]), "cabin_frames": len(shown["cabin"]),
            "objects": sum(1 for r in data.tables["objects"] if r["frame"] in shown_scene),
            "events": n_events, "every_n": every_n}
