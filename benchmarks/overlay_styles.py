"""Overlay reading per camera style of the simulator, with the boxes `calibrate` proposes.

    python -m benchmarks.overlay_styles [--seconds 12] [--fps 10] [--size 1280x720] [--seed 5]

For each style in `sim.overlay.CAMERA_STYLES` (fonts, places, bands, labels, date orders,
12 h clocks, leading zeros, dashes before the first GPS fix, coordinates) one simulated drive
is rendered; the overlay is proposed from the video alone (as `drivelake calibrate` does) and
read on every frame, then compared with the truth the simulator drew. A second read with the
boxes the simulator's own profile gives separates finding the overlay from reading it.
Prints one row per style: the share of frames whose date-time, speed and position are exact.
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
import time
from pathlib import Path

from drivelake.ingest.overlay.per_file import proposed_camera, read_file
from drivelake.ingest.profile import load_profile
from drivelake.sim.drive import DriveSpec, profile_toml, write_drive
from drivelake.sim.overlay import CAMERA_STYLES, OverlayStyle
from drivelake.sim.world import Route


def style_drive(out: Path, style: OverlayStyle, seconds: float, fps: float,
                size: tuple[int, int], seed: int) -> tuple[Path, Path, list[dict[str, object]]]:
    """One drive in `style`: (scene video, profile, truth frames of the scene camera)."""
    spec = DriveSpec("P01", "drive_01", dt.datetime(2026, 5, 4, 11, 59, 50, 400000), "UTC",
                     seconds, fps, size, style, Route(42.36, -71.06, 40.0), seed)
    truth = write_drive(out, spec)
    profile = out / "P01" / "profile.toml"
    profile.write_text(profile_toml(spec))
    video = next((out / "P01" / "drive_01").glob("scene*.mp4"))
    return video, profile, [f for f in truth["frames"] if f["camera"] == "scene"]


def exact_shares(records: list[dict[str, object]], truth: list[dict[str, object]],
                 wrong: list[str] | None = None) -> dict[str, float]:
    """Share of frames whose time, speed and position (where shown) equal the truth; each
    wrong frame described in `wrong` when given."""
    hits = {"time": 0, "speed": 0, "position": 0, "all": 0}
    for record, want in zip(records, truth, strict=False):
        time_ok = record["time"] == want["shown_time"].isoformat()
        speed, want_speed = record["speed_mps"], want["shown_speed_mps"]
        speed_ok = (speed is None) == (want_speed is None) and (
            speed is None or abs(float(speed) - float(want_speed)) < 0.01)
        position_ok = want["shown_lat_deg"] is None or (
            record.get("lat_deg") == want["shown_lat_deg"]
            and record.get("lon_deg") == want["shown_lon_deg"])
        for name, ok in (("time", time_ok), ("speed", speed_ok), ("position", position_ok),
                         ("all", time_ok and speed_ok and position_ok)):
            hits[name] += ok
        if wrong is not None and not (time_ok and speed_ok and position_ok):
            wrong.append(f"  frame {record['frame']}: read {record['time']} "
                         f"{record['speed_mps']} m/s, shown {want['shown_time'].isoformat()} "
                         f"{want_speed} m/s")
    return {name: count / len(truth) for name, count in hits.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument("--fps", type=float, default=10.0)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--styles", nargs="*", default=list(CAMERA_STYLES))
    parser.add_argument("--verbose", action="store_true",
                        help="list each wrong frame (proposed boxes) under its style")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    print(f"{'style':20s} {'frames':>6s}  proposed: time speed  pos   all | given boxes: all"
          f"   [s]")
    worst = 1.0
    for name in args.styles:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            video, profile, truth = style_drive(Path(tmp), CAMERA_STYLES[name], args.seconds,
                                                args.fps, size, args.seed)
            given = exact_shares(read_file(video, load_profile(profile).cameras["scene"]), truth)
            try:
                camera, _ = proposed_camera(video)
                wrong: list[str] = []
                proposed = exact_shares(read_file(video, camera), truth, wrong)
            except ValueError as exc:
                print(f"{name:20s} nothing proposed: {exc}")
                worst = 0.0
                continue
        worst = min(worst, proposed["all"])
        print(f"{name:20s} {len(truth):6d}  {proposed['time']:14.1%} {proposed['speed']:5.1%} "
              f"{proposed['position']:5.1%} {proposed['all']:5.1%} | {given['all']:16.1%}"
              f"  [{time.perf_counter() - t0:.0f}]")
        if args.verbose:
            print("\n".join(wrong))
    print(f"\nworst style, proposed boxes: {worst:.1%} of frames exact (goal >= 99%)")


if __name__ == "__main__":
    main()
