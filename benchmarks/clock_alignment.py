"""How well a video without an overlay is placed in its drive log, over many logs.

    python -m benchmarks.clock_alignment [--trials 15] [--sim-seconds 40] [--sim-seeds 11]

Videos with a known speed profile: a synthetic scrolling road (exact), the real Udacity
highway clip replayed with two stops (`sim.motion_clips.retimed_clip`), and simulated city
drives at 30 fps, one per seed (their overlay ignored). Each video's image motion is computed
once; then, per trial, a drive log of the same speed is drawn with a random lead (5-30 s
before the video), a random sample phase and noise, in four kinds: 1 Hz with Doppler speed
(0.3 m/s noise), 0.5 Hz with speed, 0.5 Hz positions only (2.5 m noise), and that last one
cut to lie inside the video; for the simulated drives, whose truth gives the camera's true
positions, a fifth: 1 Hz with Doppler speed and the course over ground (1 deg noise), which
adds the turn measure against the course's rate (`ingest.align.course_rate`).

Each video's motion is measured both ways `ingest.motion_signal` knows: over the whole frame,
and on the road ahead with the horizon and hood `calibrate` finds (where it finds a horizon);
each is aligned, and `chosen` is the one ingest keeps (`drive_clock.best_alignment`). Per
video, measure and log kind it prints the median and 90th percentile of |offset error|,
how many trials were accepted (`ok`), how many accepted ones were within 0.2 s, and how
many accepted ones were more than 1 s off (confidently wrong: must be 0). Baseline: the
alignment's own cost against decoding the video once (the motion pass rides on the ingest
decode).

Before the logs, each measure's floor: the lag at which its motion, smoothed over 1.5 s,
correlates best with the video's true speed itself (no log, no noise). A log cannot place the
video closer than that lag, whatever its rate.
"""

from __future__ import annotations

import argparse
import datetime as dt
import tempfile
import time
from pathlib import Path
from typing import Final

import duckdb
import numpy as np

from drivelake.ingest.align import box_smoothed
from drivelake.ingest.calibrate import calibrate
from drivelake.ingest.drive_clock import alignments, best_alignment, log_arrays, log_turn_arrays
from drivelake.ingest.drivelog import read_drive_log
from drivelake.ingest.motion_signal import MotionSignal
from drivelake.media.video import iter_frames
from drivelake.sim.cohort import simulate
from drivelake.sim.motion_clips import (
    drive_log_csv,
    retimed_clip,
    scrolling_road,
    stop_and_go_mps,
    true_course_deg,
)

UDACITY = (Path(__file__).resolve().parents[2] / "shared" / "realdata" / "udacity-lanelines"
           / "test_videos" / "solidWhiteRight.mp4")
LOG_KINDS = {"1 Hz + speed": (1.0, True, False, False),
             "1 Hz speed+course": (1.0, True, False, True),
             "0.5 Hz + speed": (2.0, True, False, False),
             "0.5 Hz positions": (2.0, False, False, False),
             "positions, inside": (2.0, False, True, False)}
T0 = dt.datetime(2026, 5, 4, 12, tzinfo=dt.UTC)


def motion_of(path: Path) -> tuple[MotionSignal, float, float]:
    """The video's image motion, with the ground measure where `calibrate` finds a horizon
    (as ingest has it from the profile calibrate writes); seconds for decode + motion, and
    for decode only."""
    found, _ = calibrate(path)
    ground = None if found.horizon_row_px is None else (found.horizon_row_px, found.hood_row_px)
    t0 = time.perf_counter()
    signal = MotionSignal(None, ground)
    for frame in iter_frames([path]):
        signal.push(frame.gray(), frame.pts_s)
    with_motion = time.perf_counter() - t0
    t0 = time.perf_counter()
    for frame in iter_frames([path]):
        frame.gray()
    return signal, with_motion, time.perf_counter() - t0


FLOOR_SMOOTH_S: Final = 1.5
FLOOR_LAGS_S: Final = np.arange(-1.0, 1.0 + 1e-9, 0.02)


def floor_lag(motion: MotionSignal, measure: str, speed) -> tuple[float, float]:
    """(lag in s, Pearson r) at which the measure best follows the true speed: motion at video
    time t against speed at t + lag."""
    t_s, smoothed = box_smoothed(motion.times_s(), motion.values(measure), FLOOR_SMOOTH_S)
    r = [np.corrcoef(smoothed, speed(t_s + lag))[0, 1] for lag in FLOOR_LAGS_S]
    best = int(np.nanargmax(r))
    return float(FLOOR_LAGS_S[best]), float(r[best])


def udacity_rate(t: np.ndarray) -> np.ndarray:
    slow = np.ones_like(t)
    for stop_s, dwell_s in ((2.5, 1.5), (7.5, 2.0)):
        slow = np.minimum(slow, np.clip(np.maximum(stop_s - t, t - stop_s - dwell_s) / 2.0, 0, 1))
    return slow


def videos(root: Path, sim_seconds: float,
           sim_seeds: list[int]) -> dict[str, tuple[Path, object, object]]:
    """name -> (video, speed over the video's own time, course over it or None)."""
    out = {}
    scrolling_road(root / "synthetic.mp4", stop_and_go_mps, 40.0, 30.0, 15)
    out["synthetic"] = (root / "synthetic.mp4", lambda t: stop_and_go_mps(40.0 + t), None)
    if UDACITY.exists():
        retimed_clip(UDACITY, root / "udacity.mp4", udacity_rate)
        out["udacity"] = (root / "udacity.mp4", lambda t: 25.0 * udacity_rate(t), None)
    for seed in sim_seeds:
        cohort = root / f"sim{seed}"
        simulate(cohort, participants=1, drives=1, seed=seed, size=(480, 270), fps=30,
                 duration_s=sim_seconds)
        truth = duckdb.sql(f"SELECT epoch(ts_utc) AS t, speed_mps, lat_deg, lon_deg FROM "
                           f"'{cohort / 'truth' / 'frames.parquet'}' WHERE camera = 'scene' "
                           f"ORDER BY frame").fetchnumpy()
        course = true_course_deg(truth["lat_deg"], truth["lon_deg"])
        out[f"sim city {seed}"] = (cohort / "P01" / "drive_01" / "scene.mp4",
                                   lambda t, tr=truth: np.interp(t, tr["t"] - tr["t"][0],
                                                                 tr["speed_mps"]),
                                   lambda t, tr=truth, c=course: np.interp(
                                       t, tr["t"] - tr["t"][0], c))
    return out


def trial(root: Path, speed, course, duration_s: float, kind: tuple[float, bool, bool, bool],
          motion: MotionSignal, rng: np.random.Generator) -> dict[str, tuple[float, bool]]:
    """Per measure (and `chosen`: the one ingest takes), (offset error in s, accepted) for one
    random log; with a course, its heading is held outside the video."""
    every_s, with_speed, inside, with_course = kind
    lead_s = float(rng.uniform(5.0, 30.0))
    phase_s = float(rng.uniform(0.0, every_s))
    other = float(rng.uniform(0.0, 100.0))

    def logged(t):
        filming = (t >= lead_s) & (t <= lead_s + duration_s)
        return np.where(filming, speed(np.clip(t - lead_s, 0, duration_s)),
                        stop_and_go_mps(t + other))

    path = root / "log.csv"
    start = T0 + dt.timedelta(seconds=phase_s)
    heading = (None if not with_course else
               lambda t: course(np.clip(t + phase_s - lead_s, 0, duration_s)))
    drive_log_csv(path, lambda t: logged(t + phase_s), start, lead_s + duration_s + 20.0,
                  every_s, with_speed, gps_noise_m=0.0 if with_speed else 2.5,
                  seed=int(rng.integers(1 << 30)), course=heading)
    log = read_drive_log(path)
    t, v, _ = log_arrays(log)
    if inside:
        start_s = T0.timestamp() + lead_s
        keep = (t > start_s + 1.5) & (t < start_s + duration_s - 2.0)
        t, v = t[keep], v[keep]
    found = alignments(motion, t, v, log_turn_arrays(log))
    found["chosen"] = best_alignment(found)[0]
    return {m: (np.nan, False) if a is None else (a.offset_s - (T0.timestamp() + lead_s), a.ok)
            for m, a in found.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=15)
    parser.add_argument("--sim-seconds", type=float, default=40.0)
    parser.add_argument("--sim-seeds", default="11", help="comma-separated simulator seeds")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="drivelake_align_"))
    rng = np.random.default_rng(0)
    print(f"{'video':16s} {'motion':18s} {'log':18s} {'median':>7s} {'p90':>6s} {'ok':>6s} "
          f"{'ok<0.2s':>8s} {'ok>1s':>6s}")
    chosen: dict[str, np.ndarray] = {}
    seeds = [int(x) for x in args.sim_seeds.split(",")]
    for name, (path, speed, course) in videos(root, args.sim_seconds, seeds).items():
        motion, with_motion_s, decode_s = motion_of(path)
        duration_s = float(motion.times_s()[-1])
        floors = (f"{m} {lag:+.2f} s (r {r:.3f})" for m in motion.measures if m != "turn"
                  for lag, r in [floor_lag(motion, m, speed)])
        print(f"{name[:16]:16s} floor: best lag against the true speed: {', '.join(floors)}")
        align_s = []
        for label, kind in LOG_KINDS.items():
            if kind[3] and course is None:
                continue
            results = []
            for _ in range(args.trials):
                t0 = time.perf_counter()
                results.append(trial(root, speed, course, duration_s, kind, motion, rng))
                align_s.append(time.perf_counter() - t0)
            for measure in [m for m in results[0] if m != "chosen"] + ["chosen"]:
                e = np.array([abs(r[measure][0]) for r in results])
                ok = np.array([r[measure][1] for r in results])
                counts = np.array([len(ok), ok.sum(), np.sum(ok & (e < 0.2)),
                                   np.sum(ok & (e > 1.0))])
                if measure == "chosen":
                    chosen[label] = chosen.get(label, 0) + counts
                print(f"{name[:16]:16s} {measure[:18]:18s} {label:18s} {np.nanmedian(e):7.3f} "
                      f"{np.nanquantile(e, 0.9):6.3f} {counts[1]:3d}/{counts[0]:<2d} "
                      f"{counts[2]:5d}/{counts[1]:<2d} {counts[3]:6d}")
        print(f"{'':23s} decode {decode_s:.2f} s, decode + motion {with_motion_s:.2f} s "
              f"(ratio {decode_s / with_motion_s:.2f}); one trial {np.median(align_s):.2f} s")
    for label, (n, ok, close, wrong) in chosen.items():
        print(f"all videos, chosen, {label:18s}: {ok}/{n} accepted, {close} within 0.2 s, "
              f"{wrong} more than 1 s off")


if __name__ == "__main__":
    main()
