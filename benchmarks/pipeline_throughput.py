"""The whole processing pipeline against decode-only on the same simulated drive, in one run.

    python -m benchmarks.pipeline_throughput [--seconds 20] [--size 1920x1080]

One simulated drive (scene at --size, cabin at 2/3 of it) is ingested into a temporary lake;
then, on one core: decode-only of both videos (luma, and to BGR as the colour processors need),
the engine's whole-drive job with every processor (objects, stoplines, motion on the scene;
headpose on the cabin), and each processor alone on 150 pre-decoded frames. Prints frames/s,
the ratio to decode-only and the real-time factor (video seconds per wall second, both cameras),
and the lake's bytes per video frame per table against the videos' bytes per frame. Last, the
same drive twice (as two participants) through `drivelake process --full --workers 2`: the
machine's real-time factor with both cores busy, against the same two drives' decode-only.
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
from drivelake.processors.engine import plan, process_drive, run
from drivelake.processors.registry import PROCESSORS
from drivelake.warehouse import Lake

SAMPLE_FRAMES = 150


def per_processor_ms(job, name: str) -> float:
    cls = PROCESSORS[name]
    frames = job.cameras[cls.camera]
    ctx = DriveContext(job.participant_id, job.drive_id, cls.camera, frames.fps, frames.width_px,
                       frames.height_px, frames.ts_s, frames.dist_m, frames.speed_mps,
                       job.profile.camera(cls.camera))
    proc = cls(ctx, job.profile.overrides(name))
    decoded = []
    for frame in iter_frames([Path(f) for f in frames.files]):
        decoded.append((frame.index, frame.gray().copy(),
                        frame.bgr() if cls.needs_colour else None))
        if len(decoded) == SAMPLE_FRAMES:
            break
    t0 = time.perf_counter()
    for index, gray, bgr in decoded:
        proc.frame(index, gray, bgr)
    return (time.perf_counter() - t0) / len(decoded) * 1000


def main() -> None:
    args, participant = clip_from_args(__doc__.splitlines()[0])
    lake = Lake(tempfile.mkdtemp(prefix="drivelake_bench_pipeline_"))
    ingest(participant.parent, lake, progress=False, echo=lambda _l: None)
    [job], _, _ = plan(lake, full=True)
    scene = [Path(f) for f in job.cameras["scene"].files]
    cabin = [Path(f) for f in job.cameras["cabin"].files]
    n_s, t_s = decode_only(scene)
    n_c, t_c = decode_only(cabin)
    _, t_sb = decode_only(scene, colour=True)
    _, t_cb = decode_only(cabin, colour=True)
    t0 = time.perf_counter()
    _, results = process_drive(job)
    t_all = time.perf_counter() - t0
    failed = [r.name for r in results if r.status != "ok"]
    video_s = n_s / job.cameras["scene"].fps
    s_w, s_h = job.cameras["scene"].width_px, job.cameras["scene"].height_px
    c_w, c_h = job.cameras["cabin"].width_px, job.cameras["cabin"].height_px
    print(f"drive: {video_s:.0f} s; scene {s_w}x{s_h} {n_s} frames, cabin {c_w}x{c_h} {n_c} frames")
    print(f"decode-only, luma:  scene {n_s / t_s:7.1f} frames/s, cabin {n_c / t_c:7.1f} frames/s, "
          f"both {video_s / (t_s + t_c):5.1f}x real time")
    print(f"decode-only, BGR:   scene {n_s / t_sb:7.1f} frames/s, "
          f"cabin {n_c / t_cb:7.1f} frames/s, both {video_s / (t_sb + t_cb):5.1f}x real time")
    print(f"pipeline (all processors, one core): {t_all:.1f} s = {video_s / t_all:.2f}x real time, "
          f"ratio to luma decode-only {(t_s + t_c) / t_all:.3f}"
          + (f"; FAILED: {failed}" if failed else ""))
    for name in PROCESSORS:
        ms = per_processor_ms(job, name)
        print(f"  {name:<10} {ms:7.2f} ms/frame alone = {1000 / ms:7.1f} frames/s")
    for result in results:
        for table, data in result.tables.items():
            lake.write_drive(table, data, job.participant_id, job.drive_date, job.drive_id)
    storage(lake, scene + cabin, n_s + n_c)
    shutil.rmtree(lake.root)
    two_workers(participant, 2 * video_s, 2 * (t_s + t_c))


def two_workers(participant: Path, video_s: float, decode_s: float) -> None:
    """The clip as two participants' drives through the engine on two worker processes."""
    src = Path(tempfile.mkdtemp(prefix="drivelake_bench_two_"))
    for pid in ("P01", "P02"):
        shutil.copytree(participant, src / pid)
    lake = Lake(src / "lake")
    ingest(src, lake, progress=False, echo=lambda _l: None)
    t0 = time.perf_counter()
    failed = run(lake, full=True, workers=2, echo=lambda _l: None, progress=False)
    t_run = time.perf_counter() - t0
    print(f"two drives, --workers 2 (whole machine): {t_run:.1f} s for {video_s:.0f} s of video "
          f"= {video_s / t_run:.2f}x real time (both cameras; luma decode-only on one core "
          f"{video_s / decode_s:.1f}x); {failed} failed; includes the derived tables")
    shutil.rmtree(src)


def storage(lake: Lake, videos: list[Path], n_frames: int) -> None:
    """Lake bytes per video frame (both cameras) per table, against the videos' own bytes."""
    video_bytes = sum(p.stat().st_size for p in videos)
    print(f"storage per video frame (both cameras, {n_frames} frames): videos "
          f"{video_bytes / n_frames:,.0f} B")
    total = 0
    for table in sorted(p.name for p in lake.root.iterdir() if p.is_dir() and
                        not p.name.startswith(".")):
        size = sum(f.stat().st_size for f in (lake.root / table).rglob("*.parquet"))
        total += size
        print(f"  {table:<20} {size / n_frames:9.1f} B/frame")
    print(f"  lake total           {total / n_frames:9.1f} B/frame = "
          f"{total / video_bytes:.2%} of the videos")


if __name__ == "__main__":
    main()
