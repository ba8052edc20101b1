"""Simulator rendering speed: one drive with both cameras, against its own duration.

    python -m benchmarks.sim_render [--seconds 60] [--size 960x540] [--preset default]

Prints the wall time of `write_drive` (render + H.264 encode of scene and cabin, truth) and the
real-time factor, then the per-frame cost of each part measured on the same drive's frames:
scene render, cabin render, and encode of the scene stream alone.
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from drivelake.media.encode import H264Writer
from drivelake.sim.cabin import CabinRenderer
from drivelake.sim.cli import parse_size
from drivelake.sim.drive import DriveSpec, write_drive
from drivelake.sim.overlay import OverlayStyle
from drivelake.sim.presets import PRESETS
from drivelake.sim.scene import SceneCamera, SceneRenderer
from drivelake.sim.world import Route, assign_controls, assign_light_arrays, simulate_motion

SAMPLE_FRAMES = 150


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--preset", default="default", choices=sorted(PRESETS))
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    size = parse_size(args.size)
    spec = DriveSpec("P01", "drive_01", dt.datetime(2026, 5, 4, 8, 0, 0, 500000), "UTC",
                     args.seconds, 30.0, size, OverlayStyle(), Route(42.0, -71.0, 30.0),
                     args.seed, preset=PRESETS[args.preset])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = write_drive(Path(tmp), spec)
        wall_s = time.perf_counter() - t0
        n = rows["drives"][0]["n_frames"]
        print(f"write_drive {args.seconds:g} s at {args.size} ({n} frames, 2 cameras): "
              f"{wall_s:.1f} s wall, {args.seconds / wall_s:.2f}x real time; "
              f"{len(rows['visits'])} visits, "
              f"{sum(r['kind'] == 'turn' for r in rows['turns'])} turns")
        motion = simulate_motion(np.random.default_rng(args.seed), args.seconds, 30.0, "x",
                                 PRESETS[args.preset])
        controlled = assign_controls(np.random.default_rng(2), motion.intersections)
        motion = replace(motion, intersections=assign_light_arrays(np.random.default_rng(1),
                                                                   controlled))
        scene = SceneRenderer(SceneCamera(*size), np.random.default_rng(0), motion.intersections,
                              motion.path)
        cabin = CabinRenderer(*spec.cabin_size, np.random.default_rng(0), 10.0, 0.8)
        ks = np.linspace(0, motion.n_frames - 1, SAMPLE_FRAMES).astype(int)
        t0 = time.perf_counter()
        frames = [scene.render(float(motion.odometer_m[k])) for k in ks]
        scene_ms = (time.perf_counter() - t0) / len(ks) * 1000
        t0 = time.perf_counter()
        for k in ks:
            cabin.render(float(20 * np.sin(k / 30)))
        cabin_ms = (time.perf_counter() - t0) / len(ks) * 1000
        t0 = time.perf_counter()
        writer = H264Writer(Path(tmp) / "bench.mp4", 30.0, *size)
        for f in frames:
            writer.write(f)
        writer.close()
        encode_ms = (time.perf_counter() - t0) / len(ks) * 1000
    print(f"per frame: scene render {scene_ms:.1f} ms, cabin render {cabin_ms:.1f} ms, "
          f"scene encode {encode_ms:.1f} ms; one frame pair in {wall_s / n * 1000:.1f} ms overall")


if __name__ == "__main__":
    main()
