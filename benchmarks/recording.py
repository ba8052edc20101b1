"""A visit's Rerun recording against decoding the same window, in one run.

    python -m benchmarks.recording [--seconds 40] [--size 1920x1080]

The benchmark clip (a simulated straight drive, scene at --size and cabin at 2/3 of it) is
ingested with one mark at its middle and a ±180 m visit window (`visit_half_window_m`), so the
visit is about 30 s long (--seconds 40 or more). Printed: the
window's frames and seconds; decode-only of that window (scene and cabin, to BGR); the whole
`drivelake view --out` recording (queries, clips with the camera's H.264 packets copied,
signals, boxes) with its size; and, as the old way, re-encoding the two windows alone.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from benchmarks.ingest_throughput import clip_from_args
from drivelake.explorer.clip import reencode
from drivelake.explorer.data import load
from drivelake.explorer.view import record
from drivelake.ingest.marks import import_marks
from drivelake.ingest.pipeline import ingest
from drivelake.media.video import iter_window
from drivelake.warehouse import Lake, connect

HALF_WINDOW_M = 180.0  # at the clip's ~11.7 m/s: a 30 s visit


def _lake_with_a_visit(participant: Path) -> tuple[Lake, str]:
    lake = Lake(tempfile.mkdtemp(prefix="drivelake_bench_recording_"))
    (Path(lake.root) / "params.toml").write_text(f"visit_half_window_m = {HALF_WINDOW_M}\n")
    ingest(participant.parent, lake, progress=False, echo=lambda _l: None)
    [(lat, lon)] = connect(lake).sql("""
        SELECT lat_deg, lon_deg FROM frame_positions WHERE lat_deg IS NOT NULL
        ORDER BY abs(frame - (SELECT max(frame) / 2 FROM frame_positions)) LIMIT 1""").fetchall()
    marks = Path(lake.root) / "marks.csv"
    marks.write_text(f"mark_id,lat,lon\nmiddle,{lat},{lon}\n")
    with lake.writer():
        import_marks(marks, lake)
    [(visit_id,)] = connect(lake).sql(
        "SELECT visit_id FROM visits WHERE reason IS NULL").fetchall()
    return lake, visit_id


def main() -> None:
    args, participant = clip_from_args(__doc__.splitlines()[0])
    lake, visit_id = _lake_with_a_visit(participant)
    data = load(lake, visit_id=visit_id)
    windows = {}
    for camera in ("scene", "cabin"):
        f = data.frames[camera]
        windows[camera] = (list(data.drive[f"{camera}_files"]), f["all_pts_s"],
                           f["all_segment"], int(f["frame"][0]), int(f["frame"][-1]),
                           float(data.drive[f"{camera}_fps"]))
    n_frames = sum(w[4] - w[3] + 1 for w in windows.values())
    seconds = data.window.end_s - data.window.start_s
    t0 = time.perf_counter()
    for files, pts, seg, first, last, _ in windows.values():
        for frame in iter_window(files, pts, seg, first, last):
            frame.bgr()
    decode_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    out, counts = record(lake, visit_id, Path(lake.root) / "visit.rrd", False, 20.0)
    record_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for files, pts, seg, first, last, fps in windows.values():
        reencode(files, pts, seg, first, last, fps, 1)
    reencode_s = time.perf_counter() - t0
    print(f"visit {visit_id}: {seconds:.1f} s window, {n_frames} frames (scene {args.size} + "
          f"cabin)")
    print(f"decode-only of the window  {decode_s:6.2f} s")
    print(f"recording (.rrd)           {record_s:6.2f} s  ({record_s / decode_s:.2f}x decode; "
          f"{out.stat().st_size / 1e6:.1f} MB, {counts['scene_frames']} scene frames)")
    print(f"old way: re-encode windows {reencode_s:6.2f} s  ({reencode_s / decode_s:.2f}x decode)")


if __name__ == "__main__":
    main()
