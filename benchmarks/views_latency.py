"""`visit_summary` latency at study scale, tables generated directly (no video).

    python -m benchmarks.views_latency [--drives 100] [--visits-per-drive 100] [--fps 30]
                                       [--workers 2] [--keep DIR]

Each drive runs straight north at 15 m/s with a mark every 300 m; scene and cabin frames at
`--fps`, fixes every 2 s, a stop sign seen for 25 frames before every mark, a motion row per
scene frame and a head-pose row per cabin frame with a glance left before every mark; all four
processors recorded as run. The derived tables are computed once (as `process` does), then:
connect, `visit_summary` over every visit, and one visit. Printed beside them, in the same
run: a plain count over the frames table (the scan cost alone), one drive's derived tables
recomputed, and the same connect with the views computed live.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from drivelake.warehouse import Lake, RunLog, connect, connection_mode
from drivelake.warehouse.derive import DERIVED_VIEWS, derive_drive, lake_drives, refresh
from drivelake.warehouse.params import load_params

SPEED_MPS = 15.0
SPACING_M = 300.0
M_PER_DEG = 6371008.8 * math.pi / 180
T0_US = int(dt.datetime(2026, 5, 1, tzinfo=dt.UTC).timestamp() * 1e6)


def _keys(pid: str, drive: str, n: int) -> dict[str, pa.Array]:
    return {"participant_id": pa.array([pid] * n), "drive_id": pa.array([drive] * n)}


def _ts(start_us: int, seconds: np.ndarray) -> pa.Array:
    return pa.array(start_us + np.round(seconds * 1e6).astype(np.int64),
                    pa.timestamp("us", tz="UTC"))


def build_drive(lake: Lake, d: int, per_drive: int, fps: float) -> list[dict]:
    """One drive's tables; returns its marks."""
    pid, day = f"P{d % 20:02d}", dt.date(2026, 5 + d % 6, 1 + d % 28)
    drive = f"{pid}_d{d:04d}"
    lon = -71.0 + d * 0.01
    n = int((per_drive + 1) * SPACING_M / SPEED_MPS * fps)
    k = np.arange(n)
    t_s = k / fps
    start_us = T0_US + d * 86_400_000_000
    frame_cols = {"frame": k, "ts_utc": _ts(start_us, t_s), "dist_m": t_s * SPEED_MPS,
                  "speed_mps": np.full(n, SPEED_MPS, np.float32)}
    scene = pa.table({**_keys(pid, drive, n), "camera": pa.array(["scene"] * n), **frame_cols})
    cabin = pa.table({**_keys(pid, drive, n), "camera": pa.array(["cabin"] * n), **frame_cols})
    lake.write_drive("frames", pa.concat_tables([scene, cabin]), pid, day, drive)
    fixes = k[:: int(2 * fps)]
    lake.write_drive("waypoints", pa.table({
        **_keys(pid, drive, len(fixes)), "seq": np.arange(len(fixes), dtype=np.int32),
        "ts_utc": _ts(start_us, fixes / fps),
        "lat_deg": 42.0 + fixes / fps * SPEED_MPS / M_PER_DEG,
        "lon_deg": np.full(len(fixes), lon), "usable": np.ones(len(fixes), bool)}), pid, day, drive)
    marks, sign_frames = [], []
    yaw = np.zeros(n, np.float32)
    for v in range(per_drive):
        at_m = (v + 1) * SPACING_M
        marks.append({"mark_id": f"{drive}_m{v}", "lat_deg": 42.0 + at_m / M_PER_DEG,
                      "lon_deg": lon, "source_file": "bench"})
        first = int((at_m - 40) / SPEED_MPS * fps)
        sign_frames.append(np.arange(first, first + 25))
        glance = int((at_m - 10) / SPEED_MPS * fps)
        yaw[glance:glance + int(fps)] = 45.0
    frames = np.concatenate(sign_frames)
    m = len(frames)
    lake.write_drive("objects", pa.table({
        **_keys(pid, drive, m), "frame": frames, "det_no": np.zeros(m, np.int16),
        "class": pa.array(["stop sign"] * m), "score": np.full(m, 0.8, np.float32),
        "x0_px": np.full(m, 1500, np.float32), "y0_px": np.full(m, 400, np.float32),
        "x1_px": np.full(m, 1560, np.float32), "y1_px": np.full(m, 460, np.float32)}),
        pid, day, drive)
    still = np.zeros(n, np.float32) + 3.0
    lake.write_drive("motion", pa.table({**_keys(pid, drive, n), "frame": k, "m1_px": still,
                                         "m2_px": still, "m1_smooth_px": still,
                                         "m2_smooth_px": still}), pid, day, drive)
    lake.write_drive("headpose", pa.table({**_keys(pid, drive, n), "frame": k, "yaw_deg": yaw,
                                           "pitch_deg": np.zeros(n, np.float32),
                                           "face_found": np.ones(n, bool)}), pid, day, drive)
    lake.write_drive("drives", pa.Table.from_pylist([{
        "participant_id": pid, "drive_id": drive, "drive_date": day,
        "scene_width_px": 1920, "scene_height_px": 1080, "scene_fps": fps,
        "cabin_fps": fps}]), pid, day, drive)
    return marks


def build(lake: Lake, n_drives: int, per_drive: int, fps: float) -> None:
    log = RunLog(lake)
    marks = []
    for d in range(n_drives):
        marks += build_drive(lake, d, per_drive, fps)
        for step in ("stoplines", "motion", "objects", "headpose"):
            log.records.append({"run_id": log.run_id, "participant_id": f"P{d % 20:02d}",
                                "drive_id": f"P{d % 20:02d}_d{d:04d}", "step": step,
                                "status": "ok", "started_utc": dt.datetime.now(dt.UTC)})
    lake.write_batch("runs", pa.Table.from_pylist(log.records), log.run_id)
    lake.write_batch("marks", pa.Table.from_pylist(marks), "bench")


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--drives", type=int, default=100)
    parser.add_argument("--visits-per-drive", type=int, default=100)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--workers", type=int, default=2, help="processes for the derived tables")
    parser.add_argument("--keep", type=Path, help="build the lake here and keep it (reused "
                                                  "when it is already there)")
    args = parser.parse_args()
    lake = Lake(args.keep or tempfile.mkdtemp(prefix="drivelake_bench_views_"))
    if not lake.files("drives"):
        _, t_build = _timed(lambda: build(lake, args.drives, args.visits_per_drive, args.fps))
        print(f"generated {args.drives} drives, {args.drives * args.visits_per_drive} visits, "
              f"in {t_build:.0f} s")
        with lake.writer():
            _, t_derive = _timed(lambda: refresh(lake, echo=print, workers=args.workers))
        print(f"derived tables of every drive: {t_derive:.0f} s ({args.workers} processes)")
    con, t_connect = _timed(lambda: connect(lake))
    print(f"connection mode: {connection_mode(con)}")
    (n_frames,), t_base = _timed(lambda: con.execute("SELECT count(*) FROM frames").fetchone())
    rows, t_all = _timed(lambda: con.execute(
        "SELECT count(*), count(entry_frame), sum(scans_inside) FROM visit_summary").fetchone())
    one = con.execute("SELECT visit_id FROM visits LIMIT 1 OFFSET ?", [rows[0] // 2]).fetchone()[0]
    _, t_one = _timed(lambda: con.execute("SELECT * FROM visit_summary WHERE visit_id = ?",
                                          [one]).fetchall())
    drive = lake_drives(lake)[0]
    staging = Path(tempfile.mkdtemp(prefix="drivelake_bench_derive_"))
    _, t_drive = _timed(lambda: derive_drive(lake, drive, load_params(None), list(DERIVED_VIEWS),
                                             staging))
    shutil.rmtree(staging)
    print(f"baseline count(*) over {n_frames} frames: {t_base * 1000:.0f} ms")
    print(f"connect: {t_connect:.2f} s; visit_summary, all {rows[0]} visits ({rows[1]} with "
          f"bounds, {rows[2]} scans inside them): {t_all:.3f} s; connect + query "
          f"{t_connect + t_all:.2f} s (target <= 1 s); ratio to the frame count "
          f"{(t_connect + t_all) / t_base:.1f}x")
    print(f"visit_summary, one visit: {t_one * 1000:.0f} ms (target <= 30 ms)")
    print(f"one drive's derived tables recomputed: {t_drive:.2f} s")
    if rows[0] <= 20_000:  # live binding and snapshots take minutes beyond
        live, t_live = _timed(lambda: connect(lake, live=False, params=_other_params(lake)))
        _, t_live_q = _timed(lambda: live.execute("SELECT count(*) FROM visit_summary").fetchone())
        print(f"the same with the views computed live (other parameters): connect "
              f"{t_live:.2f} s + query {t_live_q:.3f} s")
    if not args.keep:
        shutil.rmtree(lake.root)


def _other_params(lake: Lake) -> Path:
    path = lake.root.parent / f"{lake.root.name}_other_params.toml"
    path.write_text("scan_yaw_threshold_deg = 21\n")
    return path


if __name__ == "__main__":
    main()
