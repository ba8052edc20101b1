"""Drives without a burned-in overlay: the clock from the log's speed against the image motion,
else the container's creation_time, a time in the file name or start_utc.txt."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from ingest.pipeline import ingest
from media.encode import H264Writer
from warehouse import Lake, connect

FPS = 15
LOG_T0 = dt.datetime(2026, 5, 4, 12, 0, 0, tzinfo=dt.UTC)
VIDEO_START_S = 40.37  # where the video starts in the log's time: what alignment must find
VIDEO_S = 30.0
LOG_S = 120.0
PX_PER_M = 6.0


def true_speed_mps(t_s: np.ndarray) -> np.ndarray:
    """Stop-and-go: cruising, easing, a stop, an accelerating start, repeated with variety."""
    t = np.asarray(t_s, float)
    base = 9.0 + 3.0 * np.sin(t / 7.0)
    for stop_s, dwell_s in ((28.0, 3.0), (52.0, 5.0), (63.0, 2.5), (95.0, 4.0)):
        ease = np.clip(np.maximum(stop_s - t, t - stop_s - dwell_s) / 3.0, 0.0, 1.0)
        base = np.minimum(base, base * ease)
    return base


def _video(path: Path, metadata: dict[str, str] | None = None) -> None:
    """A textured road scrolling by at the true speed (the bottom half of a 320x180 frame)."""
    rng = np.random.default_rng(3)
    road = cv2.GaussianBlur((rng.random((6000, 320)) * 255).astype(np.uint8), (0, 0), 1.5)
    t = VIDEO_START_S + np.arange(int(VIDEO_S * FPS)) / FPS
    rows = np.cumsum(true_speed_mps(t)) / FPS * PX_PER_M
    with H264Writer(path, FPS, 320, 180, metadata=metadata) as writer:
        for row in rows:
            frame = np.full((180, 320, 3), 120, np.uint8)
            top = int(row) % (len(road) - 90)
            frame[90:] = road[top:top + 90, :, None]
            writer.write(frame)


def _log(path: Path, every_s: float, with_speed: bool) -> None:
    fine = np.arange(0.0, LOG_S, 0.01)
    north_m = np.cumsum(true_speed_mps(fine)) * 0.01
    m_per_deg = 6371008.8 * math.pi / 180
    lines = ["Time (UTC),Lat,Long" + (",Speed (km/h)" if with_speed else "")]
    for t in np.arange(0.0, LOG_S, every_s):
        k = int(round(t / 0.01))
        stamp = (LOG_T0 + dt.timedelta(seconds=float(t))).isoformat()
        row = f"{stamp},{42.0 + north_m[k] / m_per_deg:.7f},-71.0"
        lines.append(row + (f",{true_speed_mps(t) * 3.6:.1f}" if with_speed else ""))
    path.write_text("\n".join(lines) + "\n")


def _drive(tmp_path: Path, profile: str = "", log: tuple[float, bool] | None = (1.0, True),
           video_name: str = "scene.mp4", metadata: dict[str, str] | None = None) -> Path:
    src = tmp_path / "src"
    drive = src / "P01" / "d1"
    drive.mkdir(parents=True)
    (src / "P01" / "profile.toml").write_text(f'time_zone = "UTC"\n{profile}')
    _video(drive / video_name, metadata)
    if log:
        _log(drive / "drive_log.csv", *log)
    return src


def _ingest(src: Path, lake: Lake) -> tuple[list[str], list[str]]:
    lines: list[str] = []
    report = ingest(src, lake, progress=False, echo=lines.append)
    return report.ingested, lines


@pytest.mark.parametrize("every_s, with_speed", [(1.0, True), (2.0, False)])
def test_the_log_places_the_video_within_0_2_s(tmp_path, every_s, with_speed):
    lake = Lake(tmp_path / "lake")
    ingested, lines = _ingest(_drive(tmp_path, log=(every_s, with_speed)), lake)
    assert len(ingested) == 1, lines
    con = connect(lake)
    source, confidence, start = con.execute(
        "SELECT clock_source, clock_confidence, epoch(start_utc) FROM drives").fetchone()
    assert source == "log" and confidence > 0.8
    print(f"offset error {start - (LOG_T0.timestamp() + VIDEO_START_S):+.3f} s")
    assert abs(start - (LOG_T0.timestamp() + VIDEO_START_S)) < 0.2
    flags = con.execute("SELECT DISTINCT time_flag, speed_flag FROM frames").fetchall()
    assert flags == [("log_aligned", "log" if with_speed else "gps_positions")]
    speeds = np.array(con.execute("SELECT speed_mps FROM frames ORDER BY frame").fetchall(), float)
    truth = true_speed_mps(VIDEO_START_S + np.arange(len(speeds)) / FPS)
    assert np.mean(np.abs(speeds[:, 0] - truth)) < (0.2 if with_speed else 0.6)


def test_a_log_at_constant_speed_cannot_place_the_video_and_says_so(tmp_path):
    src = _drive(tmp_path, log=None)
    rows = ["ts_utc,lat,lon,speed_mps"] + [
        f"{(LOG_T0 + dt.timedelta(seconds=t)).isoformat()},{42 + t * 1e-4:.6f},-71,10.0"
        for t in range(120)]
    (src / "P01" / "d1" / "drive_log.csv").write_text("\n".join(rows) + "\n")
    ingested, lines = _ingest(src, Lake(tmp_path / "lake"))
    assert ingested == []
    [error] = [line for line in lines if line.startswith("error: ")]
    assert "scene.mp4: no drive clock" in error and "could not be placed in the log" in error


def test_creation_time_then_file_name_then_start_utc(tmp_path):
    lake = Lake(tmp_path / "lake")
    src = _drive(tmp_path / "a", log=None, metadata={"creation_time": "2026-05-04T12:00:40.000000Z"})
    assert _ingest(src, lake)[0]
    src = _drive(tmp_path / "b", profile='[clock]\nfile_time_pattern = "%Y%m%d_%H%M%S"\n',
                 log=None, video_name="scene_20260504_130000.mp4")
    (src / "P01" / "d1").rename(src / "P01" / "d2")
    assert _ingest(src, lake)[0]
    src = _drive(tmp_path / "c", log=None)
    (src / "P01" / "d1" / "start_utc.txt").write_text("2026-05-04T14:00:00Z\n")
    assert _ingest(src, lake)[0]
    rows = connect(lake).execute(
        "SELECT clock_source, strftime(start_utc, '%H:%M:%S') FROM drives ORDER BY 2").fetchall()
    assert rows == [("creation_time", "12:00:40"), ("file_name", "13:00:00"),
                    ("start_utc", "14:00:00")]


def test_no_clock_source_is_one_line_saying_what_to_add(tmp_path):
    ingested, lines = _ingest(_drive(tmp_path, log=None), Lake(tmp_path / "lake"))
    [error] = [line for line in lines if line.startswith("error: ")]
    assert ingested == [] and "\n" not in error
    assert "no drive clock" in error and "start_utc.txt" in error and "overlay detect" in error


def test_garbled_start_utc_names_the_file(tmp_path):
    src = _drive(tmp_path, log=None)
    (src / "P01" / "d1" / "start_utc.txt").write_text("yesterday-ish\n")
    _, lines = _ingest(src, Lake(tmp_path / "lake"))
    assert any("start_utc.txt: time 'yesterday-ish'" in line for line in lines), lines
