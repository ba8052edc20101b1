"""Ingest throughput on a 1080p30 clip, as a ratio to decode-only on the same clip.

    python -m benchmarks.ingest_throughput [--seconds 20] [--size 1920x1080]

Renders a simulated drive once (cached under the temp dir), then times, on its scene video:
decode-only (every frame decoded, luma plane touched) and the ingest overlay pass (decode,
per-field change tracking, OCR on change). Ratio = ingest frames/s / decode frames/s, the
median of REPEATS interleaved pairs (a shared machine's speed drifts). Then the whole `ingest`
of the drive (both cameras, drive log, clock fit, Parquet writes) against decode-only of both
videos.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from drivelake.ingest.overlay.reader import read_overlay
from drivelake.ingest.pipeline import ingest
from drivelake.ingest.profile import load_profile
from drivelake.media.video import iter_frames
from drivelake.sim.cli import parse_size
from drivelake.sim.cohort import simulate
from drivelake.warehouse import Lake

REPEATS = 7


def clip(seconds: float, size: tuple[int, int]) -> Path:
    root = Path(tempfile.gettempdir()) / f"drivelake_bench_{size[0]}x{size[1]}_{seconds:g}s"
    if not (root / "truth").exists():
        simulate(root, participants=1, drives=1, seed=1, size=size, duration_s=seconds)
    return root / "P01"


def decode_only(paths: list[Path], colour: bool = False) -> tuple[int, float]:
    """(frames, seconds) to decode `paths` to luma (or to BGR, as colour processors need)."""
    t0 = time.perf_counter()
    n = 0
    for frame in iter_frames(paths):
        frame.bgr() if colour else frame.gray()
        n += 1
    return n, time.perf_counter() - t0


def overlay_pass(paths: list[Path], profile_path: Path) -> tuple[int, float, int]:
    camera = load_profile(profile_path).cameras["scene"]
    t0 = time.perf_counter()
    read = read_overlay(paths, camera)
    return read.n_frames, time.perf_counter() - t0, read.n_recognised


def clip_from_args(description: str) -> tuple[argparse.Namespace, Path]:
    """`--seconds` and `--size` of the benchmark clip, and the clip's participant folder."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--size", default="1920x1080")
    args = parser.parse_args()
    return args, clip(args.seconds, parse_size(args.size))


def main() -> None:
    args, participant = clip_from_args(__doc__)
    video = [participant / "drive_01" / "scene.mp4"]
    overlay_pass(video, participant / "profile.toml")  # warm the OCR model and file cache
    ratios = []
    for _ in range(REPEATS):  # interleaved: a shared machine's speed drifts between runs
        n_dec, t_dec = decode_only(video)
        n_ing, t_ing, n_ocr = overlay_pass(video, participant / "profile.toml")
        fps_dec, fps_ing = n_dec / t_dec, n_ing / t_ing
        ratios.append(fps_ing / fps_dec)
        print(f"decode-only {fps_dec:7.1f} frames/s, ingest overlay {fps_ing:7.1f} frames/s "
              f"({n_ocr} OCR calls, {n_ocr / (n_ing / 30):.1f} per video second): "
              f"ratio {ratios[-1]:.2f}")
    print(f"clip: {args.size} {n_dec} frames ({args.seconds:g} s at 30 fps)")
    print(f"ratio ingest/decode, median of {REPEATS} = {float(np.median(ratios)):.2f} "
          f"(range {min(ratios):.2f}-{max(ratios):.2f}; target >= 0.8)")
    both = [participant / "drive_01" / "scene.mp4"], [participant / "drive_01" / "cabin.mp4"]
    t_both = sum(decode_only(v)[1] for v in both)
    lake_root = Path(tempfile.mkdtemp(prefix="drivelake_bench_lake_"))
    t0 = time.perf_counter()
    ingest(participant.parent, Lake(lake_root), progress=False, echo=lambda _l: None)
    t_full = time.perf_counter() - t0
    shutil.rmtree(lake_root)
    print(f"whole drive (scene + cabin): decode-only {t_both:.2f} s, ingest {t_full:.2f} s, "
          f"ratio {t_both / t_full:.2f}; {args.seconds / t_full:.1f}x real time")


if __name__ == "__main__":
    main()
