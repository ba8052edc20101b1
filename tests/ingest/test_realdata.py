"""Overlay OCR on real dashcam footage, against the transcriptions in each SOURCE.md."""

import datetime as dt

import numpy as np
import pytest

from drivelake.ingest.clock import EPOCH, fit_clock
from drivelake.ingest.overlay.per_file import proposed_camera, read_file
from drivelake.ingest.overlay.reader import read_overlay
from tests.conftest import GARMIN_MP4, NEXTBASE_JPG, need_real


@pytest.fixture(scope="module")
def garmin_camera():
    camera, _ = proposed_camera(need_real(GARMIN_MP4))
    return camera


def test_overlay_detect_finds_garmin_layout(garmin_camera):
    spec = garmin_camera.overlay
    assert spec.date_order == "YMD" and spec.speed_unit == "km/h"
    x0, y0, x1, _ = spec.clock_box_px
    assert y0 > 1000 and x1 - x0 > 300  # bottom strip, date + time together


def test_garmin_every_frame_reads_as_transcribed(garmin_camera):
    records = read_file(GARMIN_MP4, garmin_camera)
    assert len(records) == 48
    for r in records:
        second, kmh = (55, 7) if r["frame"] <= 22 else (56, 6)
        assert r["time"] == f"2023-02-05T10:24:{second}", r
        assert r["speed_mps"] == pytest.approx(kmh / 3.6, abs=1e-3), r


def test_garmin_fitted_clock_ticks_between_frames_22_and_23(garmin_camera):
    read = read_overlay([GARMIN_MP4], garmin_camera)
    fit = fit_clock(read.overlay_times(), read.pts_s, read.segment, "America/Bogota")
    seconds = [(EPOCH + dt.timedelta(seconds=float(s))).second for s in np.floor(fit.local_s)]
    assert seconds[:23] == [55] * 23 and seconds[23:] == [56] * 25
    assert read.n_recognised <= 20  # recognised on change only, not on all 48 x 2 crops


def test_nextbase_frame_time_date_and_speed():
    camera, _ = proposed_camera(need_real(NEXTBASE_JPG))
    assert camera.overlay.speed_unit == "mph"
    [record] = read_file(NEXTBASE_JPG, camera)
    assert record["time"] == "2021-06-06T12:42:30"
    assert record["speed_mps"] == pytest.approx(50 * 0.44704, abs=1e-3)


def test_garmin_clip_ingests_end_to_end_with_the_proposed_profile(tmp_path):
    import shutil

    from drivelake.ingest.overlay.detect import propose, sample_frames
    from drivelake.ingest.pipeline import ingest
    from drivelake.warehouse import Lake, connect

    drive = tmp_path / "src" / "G01" / "drive_a"
    drive.mkdir(parents=True)
    shutil.copy(need_real(GARMIN_MP4), drive / "scene.mp4")
    proposal = propose(sample_frames(GARMIN_MP4))
    (tmp_path / "src" / "G01" / "profile.toml").write_text(
        'time_zone = "America/Bogota"\n' + proposal.to_toml("scene"))
    lake = Lake(tmp_path / "lake")
    report = ingest(tmp_path / "src", lake, progress=False, echo=lambda _l: None)
    assert report.ingested == ["G01_20230205T152455"]  # 10:24:55 in Bogota (UTC-5)
    seconds = connect(lake).execute("""
        SELECT frame, second(ts_utc), speed_mps FROM frames WHERE frame IN (22, 23)
        ORDER BY frame""").fetchall()
    assert [(f, s) for f, s, _ in seconds] == [(22, 55), (23, 56)]
    assert seconds[0][2] == pytest.approx(7 / 3.6, abs=1e-4)


def _zoo_stills() -> list[dict[str, str]]:
    import csv

    from benchmarks.overlay_zoo import TRUTH

    return [row for row in csv.DictReader(TRUTH.open())
            if row["path"].lower().endswith((".jpg", ".png"))]


@pytest.mark.parametrize("row", _zoo_stills(), ids=lambda row: row["path"].split("/")[0])
def test_overlay_zoo_stills_read_exactly_with_the_proposed_profile(row):
    """Frames of camera makes and tools the reader was not built on (overlay-zoo): date,
    time of day, speed and (where shown) position as transcribed, with the boxes `overlay
    detect` proposes. The zoo's three videos are read by `python -m benchmarks.overlay_zoo`
    (minutes of decoding)."""
    from benchmarks.overlay_zoo import ZOO, judge, position_right

    path = need_real(ZOO / row["path"])
    camera, _ = proposed_camera(path)
    [record] = read_file(path, camera)
    assert judge(row, record) == (True, True, True), record
    assert position_right(row, record) is not False, record
