"""`drivelake calibrate`: a starter profile for a new camera, measured against known geometry.

Truth: the simulator's camera (hood row and horizon per drive, three mounts of the `hard`
preset); on real clips the hood line read by eye from a frame (the hood's top edge at the
centre of the frame: Garmin 866, Udacity vehicle-detection 668; Udacity lane-lines shows no
hood). No real clip here has a surveyed horizon, so the horizon is checked on the simulator.
"""

from __future__ import annotations

import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import duckdb
import pytest

from drivelake.ingest.calibrate import calibrate
from drivelake.ingest.pipeline import ingest
from drivelake.ingest.profile import parse_profile
from drivelake.warehouse import Lake, connect
from tests.conftest import GARMIN_MP4, REALDATA, need_real

HOOD_TOLERANCE_PX = 10
HORIZON_TOLERANCE_PX = 15


@lru_cache(maxsize=None)
def _calibrated(clip: Path):
    return calibrate(need_real(clip))[0]


@pytest.fixture(scope="module")
def three_mounts(tmp_path_factory):
    from drivelake.sim.cohort import simulate

    out = tmp_path_factory.mktemp("mounts")
    simulate(out, participants=3, drives=1, seed=21, size=(480, 270), fps=10, duration_s=12.0,
             preset="hard")
    return out


def test_hood_and_horizon_on_three_simulated_mounts(three_mounts):
    truth = duckdb.sql(f"SELECT participant_id, horizon_row_px, hood_row_px FROM "
                       f"'{three_mounts}/truth/drives.parquet' ORDER BY 1").fetchall()
    assert len({(round(h), hood) for _, h, hood in truth}) == 3  # three different mounts
    for participant, horizon_px, hood_px in truth:
        found, _ = calibrate(three_mounts / participant / "drive_01" / "scene.mp4")
        print(f"{participant}: hood {found.hood_row_px} (truth {hood_px}), "
              f"horizon {found.horizon_row_px:.1f} (truth {horizon_px:.1f})")
        assert abs(found.hood_row_px - hood_px) <= HOOD_TOLERANCE_PX
        assert abs(found.horizon_row_px - horizon_px) <= HORIZON_TOLERANCE_PX


@pytest.mark.parametrize("clip, hood_px", [
    (GARMIN_MP4, 866), (REALDATA / "udacity-vehicle-detection/test_video.mp4", 668),
    (REALDATA / "udacity-lanelines/test_videos/solidWhiteRight.mp4", 540),  # no hood in view
])
def test_hood_line_on_real_clips(clip, hood_px):
    found = _calibrated(clip)
    assert abs(found.hood_row_px - hood_px) <= HOOD_TOLERANCE_PX, found.evidence["hood"]
    assert found.stopline_box_px[3] <= found.hood_row_px  # the ROI sits above the hood


def test_the_proposed_profile_parses_once_the_time_zone_is_filled_in():
    found = _calibrated(GARMIN_MP4)
    text = found.to_toml(GARMIN_MP4)
    assert "# time_zone" in text and "hood line:" in text and "horizon:" in text
    profile = parse_profile(text.replace("# time_zone", "time_zone", 1))
    scene = profile.cameras["scene"]
    assert scene.overlay is not None and scene.stopline_box_px is not None
    assert scene.geometry.horizon_row_px == pytest.approx(found.horizon_row_px, abs=0.5)


def test_calibrate_command_writes_the_profile_and_its_png(tmp_path):
    clip = need_real(REALDATA / "udacity-lanelines/test_videos/solidWhiteRight.mp4")
    out = tmp_path / "profile.toml"
    proc = subprocess.run([sys.executable, "-m", "drivelake.cli", "calibrate", str(clip),
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert out.exists() and (tmp_path / "profile_calibration.png").stat().st_size > 1000
    assert 'file_glob = "*.mp4"' in out.read_text()  # the clip is not named scene*


def test_ingest_calibrates_a_participant_without_a_profile_and_says_so(tmp_path):
    import shutil

    clip = need_real(REALDATA / "udacity-lanelines/test_videos/solidWhiteRight.mp4")
    drive = tmp_path / "src" / "P07" / "d1"
    drive.mkdir(parents=True)
    shutil.copy(clip, drive / "scene.mp4")
    lines: list[str] = []
    lake = Lake(tmp_path / "lake")
    report = ingest(tmp_path / "src", lake, progress=False, echo=lines.append)
    profile = tmp_path / "src" / "P07" / "profile.toml"
    assert report.ingested == [] and profile.exists()
    assert any("no profile.toml: ran calibrate on scene.mp4" in line and "time_zone" in line
               for line in lines), lines
    profile.write_text(profile.read_text().replace("# time_zone", "time_zone", 1))
    (drive / "start_utc.txt").write_text("2026-05-04T12:00:00Z\n")
    report = ingest(tmp_path / "src", lake, progress=False, echo=lines.append)
    assert len(report.ingested) == 1, lines
    # the clip carries a creation_time tag, which comes before start_utc.txt (docs/input.md)
    assert connect(lake).execute("SELECT clock_source FROM drives").fetchone() == ("creation_time",)
