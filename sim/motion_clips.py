"""Videos with a known speed profile and no overlay, to test placing a video in its drive log.

- `scrolling_road`: a textured road surface streaming past at the true speed (exact truth).
- `retimed_clip`: a real clip replayed at a share of its filmed speed, frame by frame (0 = the
  car stands, 1 = as filmed), so real footage gets stops and starts whose timing is known.
- `drive_log_csv`: a drive log of that speed (1 Hz or sparser, Doppler speed or positions
  only, with GPS noise), starting a known number of seconds before the video.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable
from pathlib import Path
from typing import Final

import cv2
import numpy as np
from pyproj import Geod

from drivelake.media.encode import H264Writer
from drivelake.media.video import iter_frames, probe

SpeedFn = Callable[[np.ndarray], np.ndarray]
GEOD: Final = Geod(ellps="WGS84")


def stop_and_go_mps(t_s: np.ndarray, stops: tuple[tuple[float, float], ...] = (
        (28.0, 3.0), (52.0, 5.0), (63.0, 2.5), (95.0, 4.0))) -> np.ndarray:
    """Cruising at 6-12 m/s with (stop time, dwell) stops eased over 3 s either side."""
    t = np.asarray(t_s, float)
    speed = 9.0 + 3.0 * np.sin(t / 7.0)
    for stop_s, dwell_s in stops:
        ease = np.clip(np.maximum(stop_s - t, t - stop_s - dwell_s) / 3.0, 0.0, 1.0)
        speed = np.minimum(speed, speed * ease)
    return speed


def scrolling_road(path: Path, speed: SpeedFn, start_s: float, duration_s: float, fps: float,
                   size: tuple[int, int] = (320, 180), px_per_m: float = 6.0,
                   metadata: dict[str, str] | None = None) -> None:
    """Sky above, a textured road below streaming by at `speed(start_s + t)`."""
    width, height = size
    rng = np.random.default_rng(3)
    road = cv2.GaussianBlur((rng.random((6000, width)) * 255).astype(np.uint8), (0, 0), 1.5)
    t = start_s + np.arange(int(duration_s * fps)) / fps
    rows = np.cumsum(speed(t)) / fps * px_per_m
    half = height // 2
    with H264Writer(path, fps, width, height, metadata=metadata) as writer:
        for row in rows:
            frame = np.full((height, width, 3), 120, np.uint8)
            top = int(row) % (len(road) - (height - half))
            frame[half:] = road[top:top + height - half, :, None]
            writer.write(frame)


def retimed_clip(src: Path, out: Path, rate: SpeedFn) -> float:
    """`src` replayed at `rate(t)` of its filmed speed: output frame k shows the source frame
    the car would have reached. Returns the output's length in seconds."""
    fps = probe(src).fps
    frames = [f.bgr() for f in iter_frames([src])]
    height, width = frames[0].shape[:2]
    progress = np.cumsum(rate(np.arange(0.0, 600.0, 1.0 / fps)))  # in source frames
    n_out = int(np.searchsorted(progress, len(frames) - 1))
    with H264Writer(out, fps, width, height, crf=18) as writer:
        for k in range(n_out):
            writer.write(frames[int(progress[k])])
    return n_out / fps


def drive_log_csv(path: Path, speed: SpeedFn, start_utc: dt.datetime, duration_s: float,
                  every_s: float = 1.0, with_speed: bool = True, speed_noise_mps: float = 0.3,
                  gps_noise_m: float = 0.0, seed: int = 0,
                  course: Callable[[np.ndarray], np.ndarray] | None = None,
                  course_noise_deg: float = 1.0) -> None:
    """A log heading north at `speed(t)`, t in seconds since `start_utc`; km/h speed column
    (`Speed (km/h)`, noisy like Doppler speed) unless `with_speed` is False; with `course`
    (degrees clockwise from north at t), a `Course (deg)` column as noisy as a receiver's
    Doppler course (the positions still run north: only speed and course are of use)."""
    rng = np.random.default_rng(seed)
    fine_s = np.arange(0.0, duration_s + every_s, 0.01)
    north_m = np.cumsum(speed(fine_s)) * 0.01
    lines = ["Time (UTC),Lat,Long" + (",Speed (km/h)" if with_speed else "")
             + (",Course (deg)" if course is not None else "")]
    for t in np.arange(0.0, duration_s, every_s):
        north = float(np.interp(t, fine_s, north_m)) + rng.normal(0.0, gps_noise_m)
        stamp = (start_utc + dt.timedelta(seconds=float(t))).isoformat()
        _, lat, _ = GEOD.fwd(-71.0, 42.0, 0.0, north)  # due north along the ellipsoid
        row = f"{stamp},{lat:.7f},-71.0"
        if with_speed:
            shown = max(0.0, float(speed(np.array([t]))[0]) + rng.normal(0.0, speed_noise_mps))
            row += f",{shown * 3.6:.1f}"
        if course is not None:
            heading = float(course(np.array([t]))[0]) + rng.normal(0.0, course_noise_deg)
            row += f",{heading % 360.0:.1f}"
        lines.append(row)
    path.write_text("\n".join(lines) + "\n")


def true_course_deg(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Per position of a drive's true track (a simulated drive's truth frames), the azimuth
    to the next one in degrees clockwise from north, held while the car stands (and the last
    one repeated), unwrapped: the course a receiver's Doppler would give."""
    azimuth, _, step_m = GEOD.inv(lon_deg[:-1], lat_deg[:-1], lon_deg[1:], lat_deg[1:])
    course = np.asarray(azimuth, float)
    moving = np.flatnonzero(np.asarray(step_m) > 1e-3)
    held = course[moving[np.clip(np.searchsorted(moving, np.arange(len(course)), "right") - 1,
                                 0, None)]]
    return np.degrees(np.unwrap(np.radians(np.append(held, held[-1]))))
