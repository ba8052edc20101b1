"""Cabin frames/s through `headpose` against decode-only on the same clip, in one run.

    python -m benchmarks.headpose_throughput [--seconds 10] [--size 1920x1080] [--every 1,3]

Uses the cabin video of the simulated benchmark clip (the scene size given; the cabin is 2/3
of it), then times decode-only against decode + head crop, CLAHE, face detection and WHENet
with the processor's defaults (`rate_hz`: every 2nd frame at 30 fps) and on every Nth frame,
for each N in --every.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.ingest_throughput import clip, decode_only
from drivelake.ingest.profile import Profile, load_profile
from drivelake.media.video import iter_frames, probe
from drivelake.processors.base import DriveContext
from drivelake.processors.headpose import Headpose
from drivelake.sim.cli import parse_size


def timed_headpose(video: list[Path], profile: Profile,
                   overrides: dict[str, float]) -> tuple[int, float, int]:
    """(frames, seconds, step) of decode + headpose as the engine runs it: a frame converted to
    colour only where the processor looks at it."""
    info = probe(video[0])
    ctx = DriveContext("bench", "bench", "cabin", info.fps, info.width_px, info.height_px,
                       np.empty(0), np.empty(0), np.empty(0), profile.camera("cabin"))
    proc = Headpose(ctx, overrides)
    t0 = time.perf_counter()
    n = 0
    for frame in iter_frames(video):
        proc.frame(frame.index, frame.gray(),
                   frame.bgr() if proc.wants_colour(frame.index) else None)
        n += 1
    return n, time.perf_counter() - t0, proc.step_frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--size", default="1920x1080", help="scene size (cabin is 2/3)")
    parser.add_argument("--every", default="1,3")
    args = parser.parse_args()
    participant = clip(args.seconds, parse_size(args.size))
    drive = next(p for p in participant.iterdir() if p.is_dir())
    video = sorted(drive.glob("cabin*.mp4"))
    profile = load_profile(participant / "profile.toml")
    n_dec, t_dec = decode_only(video)
    info = probe(video[0])
    print(f"cabin clip: {info.width_px}x{info.height_px}, {n_dec} frames")
    print(f"decode-only                 {n_dec / t_dec:7.1f} frames/s")
    runs = [("defaults", {})] + [(f"every {n}", {"every_n_frames": n, "rate_hz": 0})
                                 for n in (int(v) for v in args.every.split(","))]
    for label, overrides in runs:
        n, t, step = timed_headpose(video, profile, overrides)
        print(f"decode + headpose, {label:<9} (every {step}) {n / t:7.1f} frames/s   "
              f"ratio {(n / t) / (n_dec / t_dec):.2f}")


if __name__ == "__main__":
    main()
