"""Processors on simulated drives against the simulator's geometric truth."""

from __future__ import annotations

import datetime as dt

import pytest

from ingest.pipeline import ingest
from processors.engine import run
from sim.drive import DriveSpec, profile_toml, write_drive
from sim.overlay import OverlayStyle
from sim.world import Route
from warehouse import Lake, connect

SEEDS = {"drive_46": 46, "drive_03": 3, "drive_01": 1}  # two lines; an absent line; a faint one


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    src = tmp_path_factory.mktemp("simsrc")
    truth = []
    for i, (folder, seed) in enumerate(SEEDS.items()):
        spec = DriveSpec("P01", folder, dt.datetime(2026, 5, 4, 8, i * 5, 0, 500000), "UTC", 16.0,
                         30.0, (640, 360), OverlayStyle(), Route(42.0, -71.0 + i * 0.01, 0.0), seed)
        (src / "P01").mkdir(exist_ok=True)
        (src / "P01" / "profile.toml").write_text(profile_toml(spec))
        truth += [{**row, "folder": folder} for row in write_drive(src, spec)["stoplines"]]
    lake = Lake(tmp_path_factory.mktemp("simlake"))
    assert len(ingest(src, lake, progress=False, echo=lambda _l: None).ingested) == 3
    assert run(lake, only=["stoplines", "motion"], echo=lambda _l: None, progress=False) == 0
    return lake, truth


def test_visible_stop_lines_are_crossed_within_three_frames_of_truth(processed):
    lake, truth = processed
    found = connect(lake).execute(
        "SELECT drive_id, crossing_frame FROM stopline_crossings").fetchall()
    visible = [t for t in truth if t["contrast"] >= 0.7 and not t["halts"]
               and 30 < t["crossing_frame"] < 16 * 30 - 10]
    assert len(visible) >= 3
    for line in visible:
        nearest = min((abs(f - line["crossing_frame"]) for d, f in found if d == line["drive_id"]),
                      default=999)
        assert nearest <= 3, (line, found)


def test_no_crossing_without_a_painted_line(processed):
    lake, truth = processed
    found = connect(lake).execute("SELECT drive_id, crossing_frame FROM stopline_crossings").fetchall()
    painted = {(t["drive_id"], t["crossing_frame"]) for t in truth if t["contrast"] > 0}
    for drive_id, frame in found:
        assert any(d == drive_id and abs(frame - f) <= 10 for d, f in painted), (drive_id, frame)


def test_straight_simulated_road_gives_no_turn(processed):
    lake, _ = processed
    assert connect(lake).execute("SELECT count(*) FROM turns").fetchone() == (0,)
