"""`stoplines` + `motion` throughput against decode-only on the same 1080p clip, in one run.

    python -m benchmarks.process_throughput [--seconds 20] [--size 1920x1080]

Uses the simulated clip of `benchmarks.ingest_throughput` (rendered once, cached), ingests it
into a temporary lake for the frame clock and odometer, then times decode-only against decode
feeding both processors frame by frame (the engine's inner loop, without the lake writes).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from benchmarks.ingest_throughput import clip_from_args, decode_only
from drivelake.ingest.pipeline import ingest
from drivelake.media.video import iter_frames
from drivelake.processors.base import DriveContext
from drivelake.processors.engine import plan
from drivelake.processors.motion import Motion
from drivelake.processors.stoplines import StopLines
from drivelake.warehouse import Lake


def main() -> None:
    args, participant = clip_from_args(__doc__)
    lake = Lake(tempfile.mkdtemp(prefix="drivelake_bench_lake_"))
    ingest(participant.parent, lake, progress=False, echo=lambda _l: None)
    [job], _, _ = plan(lake, full=True)
    frames = job.cameras["scene"]
    ctx = DriveContext(job.participant_id, job.drive_id, "scene", frames.fps, frames.width_px,
                       frames.height_px, frames.ts_s, frames.dist_m, frames.speed_mps,
                       job.profile.camera("scene"))
    video = [Path(f) for f in frames.files]
    n_dec, t_dec = decode_only(video)
    processors = [StopLines(ctx), Motion(ctx)]
    t0 = time.perf_counter()
    n = 0
    for frame in iter_frames(video):
        gray = frame.gray()
        for proc in processors:
            proc.frame(frame.index, gray)
        n += 1
    t_proc = time.perf_counter() - t0
    per_proc = {}
    for proc in (StopLines(ctx), Motion(ctx)):
        grays = [f.gray().copy() for f in iter_frames(video)][:150]
        t1 = time.perf_counter()
        for k, gray in enumerate(grays):
            proc.frame(k, gray)
        per_proc[proc.name] = (time.perf_counter() - t1) / len(grays) * 1000
    shutil.rmtree(lake.root)
    print(f"clip: {args.size}, {n_dec} frames")
    print(f"decode-only              {n_dec / t_dec:7.1f} frames/s")
    print(f"decode + stoplines+motion {n / t_proc:7.1f} frames/s")
    print(f"ratio = {(n / t_proc) / (n_dec / t_dec):.2f}  (target >= 0.7)")
    print("per frame alone: " + ", ".join(f"{k} {v:.2f} ms" for k, v in per_proc.items()))


if __name__ == "__main__":
    main()
