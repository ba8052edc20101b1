"""`visit_summary` latency at cohort scale, tables generated directly (no video).

    python -m benchmarks.views_latency [--drives 100] [--visits-per-drive 100]

Each drive runs straight north at 15 m/s with a mark every 300 m; frames at 10 Hz, fixes every
2 s, a stop sign seen for 25 frames before every mark, `objects` and `motion` recorded as run.
Baseline in the same run: a plain count over the frames table (the scan cost alone).
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import shutil
import tempfile
import time

import numpy as np
import pyarrow as pa

from warehouse import Lake, RunLog, connect

SPEED_MPS = 15.0
FPS = 10
SPACING_M = 300.0
M_PER_DEG = 6371008.8 * math.pi / 180


def build(lake: Lake, n_drives: int, per_drive: int) -> None:
    t0 = dt.datetime(2026, 5, 1, tzinfo=dt.UTC)
    marks = []
    log = RunLog(lake)
    for d in range(n_drives):
        pid, day = f"P{d % 20:02d}", dt.date(2026, 5 + d % 6, 1 + d % 28)
        drive = f"{pid}_d{d:04d}"
        lon = -71.0 + d * 0.01
        length_m = (per_drive + 1) * SPACING_M
        n = int(length_m / SPEED_MPS * FPS)
        k = np.arange(n)
        start = t0 + dt.timedelta(days=d)
        ts = pa.array([start + dt.timedelta(seconds=float(s)) for s in k / FPS])
        keys = {"participant_id": pa.array([pid] * n), "drive_id": pa.array([drive] * n)}
        lake.write_drive("frames", pa.table({**keys, "camera": ["scene"] * n, "frame": k,
                                             "ts_utc": ts, "dist_m": k / FPS * SPEED_MPS,
                                             "speed_mps": np.full(n, SPEED_MPS)}), pid, day, drive)
        fixes = k[:: 2 * FPS]
        lake.write_drive("waypoints", pa.table({
            "participant_id": [pid] * len(fixes), "drive_id": [drive] * len(fixes),
            "seq": np.arange(len(fixes), dtype=np.int32), "ts_utc": ts.take(pa.array(fixes)),
            "lat_deg": 42.0 + fixes / FPS * SPEED_MPS / M_PER_DEG, "lon_deg": np.full(len(fixes), lon),
            "usable": [True] * len(fixes)}), pid, day, drive)
        rows = []
        for v in range(per_drive):
            at_m = (v + 1) * SPACING_M
            marks.append({"mark_id": f"{drive}_m{v}", "lat_deg": 42.0 + at_m / M_PER_DEG,
                          "lon_deg": lon, "source_file": "bench"})
            first = int((at_m - 40) / SPEED_MPS * FPS)
            rows += [{"frame": f, "det_no": 0, "class": "stop sign", "score": 0.8,
                      "x0_px": 1500.0, "y0_px": 400.0, "x1_px": 1560.0, "y1_px": 460.0}
                     for f in range(first, first + 25)]
        objects = pa.Table.from_pylist(rows)
        objects = objects.append_column("participant_id", pa.array([pid] * len(rows)))
        objects = objects.append_column("drive_id", pa.array([drive] * len(rows)))
        lake.write_drive("objects", objects, pid, day, drive)
        lake.write_drive("drives", pa.Table.from_pylist([{
            "participant_id": pid, "drive_id": drive, "drive_date": day,
            "scene_width_px": 1920, "scene_height_px": 1080}]), pid, day, drive)
        for step in ("objects", "motion"):
            log.records.append({"run_id": log.run_id, "participant_id": pid, "drive_id": drive,
                                "step": step, "status": "ok"})
    lake.write_batch("runs", pa.Table.from_pylist(log.records), log.run_id)
    lake.write_batch("marks", pa.Table.from_pylist(marks), "bench")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--drives", type=int, default=100)
    parser.add_argument("--visits-per-drive", type=int, default=100)
    args = parser.parse_args()
    lake = Lake(tempfile.mkdtemp(prefix="drivelake_bench_views_"))
    t0 = time.perf_counter()
    build(lake, args.drives, args.visits_per_drive)
    print(f"generated {args.drives * args.visits_per_drive} visits in {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    con = connect(lake)
    t_connect = time.perf_counter() - t0
    t0 = time.perf_counter()
    n_frames = con.execute("SELECT count(*) FROM frames").fetchone()[0]
    t_base = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = con.execute("SELECT count(*), count(entry_frame) FROM visit_summary").fetchone()
    t_all = time.perf_counter() - t0
    one = con.execute("SELECT visit_id FROM visits LIMIT 1 OFFSET ?", [rows[0] // 2]).fetchone()[0]
    t0 = time.perf_counter()
    con.execute("SELECT * FROM visit_summary WHERE visit_id = ?", [one]).fetchall()
    t_one = time.perf_counter() - t0
    print(f"connect (binds every view, snapshots the heavy ones): {t_connect:.2f} s")
    print(f"baseline count over {n_frames} frames: {t_base * 1000:.0f} ms")
    print(f"visit_summary, all {rows[0]} visits ({rows[1]} with bounds): {t_all:.3f} s after "
          f"connect; connect + query {t_connect + t_all:.2f} s (target <= 2 s)")
    print(f"visit_summary, one visit: {t_one * 1000:.0f} ms (target <= 50 ms)")
    shutil.rmtree(lake.root)


if __name__ == "__main__":
    main()
