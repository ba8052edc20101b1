"""Processors on simulated drives against the simulator's geometric truth."""

from __future__ import annotations

import datetime as dt
import re

import pytest

from drivelake.ingest.pipeline import ingest
from drivelake.processors.engine import run
from drivelake.sim.drive import DriveSpec, profile_toml, write_drive
from drivelake.sim.overlay import OverlayStyle
from drivelake.sim.world import Route
from drivelake.warehouse import Lake, connect

# two visible lines (one with STOP painted before it) and a right turn; an absent line with
# STOP text and a visible one on a straight route; a left and a right turn, a crosswalk and a
# lane arrow
SEEDS = {"drive_56": 56, "drive_57": 57, "drive_106": 106}
SECONDS = 24.0


def _exact_calibration(profile: str, spec: DriveSpec) -> str:
    """The profile with the vehicle's true calibration: the stop-line ROI just above the hood
    edge, the camera's height, field of view and horizon, the overlay's lag. These tests check
    the processors' rules; the held-out benchmark measures them with what a user would know."""
    w, h = spec.scene_size
    camera = spec.vehicle.scene_camera(spec.scene_size)
    hood = camera.hood_row_px
    roi_w, roi_h = round(500 * w / 1920), round(100 * h / 1080)
    box = f"box_px = [{w // 2 - roi_w // 2}, {hood - roi_h - 2}, {w // 2 + roi_w // 2}, {hood - 2}]"
    profile = re.sub(r"(\[scene\.stopline\]\n)box_px = \[[^\]]*\]",
                     lambda m: m.group(1) + box, profile)
    profile = re.sub(r"height_m = .*\nhfov_deg = .*\n",
                     f"height_m = {camera.height_m}\nhfov_deg = {camera.hfov_deg}\n"
                     f"horizon_row_px = {camera.horizon_px}\n", profile)
    return re.sub(r"(speed_unit = .*\n)", rf"\1speed_lag_s = {spec.vehicle.speed_lag_s}\n", profile)


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    src = tmp_path_factory.mktemp("simsrc")
    truth, turns = [], []
    for i, (folder, seed) in enumerate(SEEDS.items()):
        spec = DriveSpec("P01", folder, dt.datetime(2026, 5, 4, 8, i * 5, 0, 500000), "UTC",
                         SECONDS, 30.0, (640, 360), OverlayStyle(),
                         Route(42.0, -71.0 + i * 0.01, 0.0), seed)
        (src / "P01").mkdir(exist_ok=True)
        (src / "P01" / "profile.toml").write_text(_exact_calibration(profile_toml(spec), spec))
        rows = write_drive(src, spec)
        truth += [{**row, "folder": folder} for row in rows["stoplines"]]
        turns += rows["turns"]
    lake = Lake(tmp_path_factory.mktemp("simlake"))
    assert len(ingest(src, lake, progress=False, echo=lambda _l: None).ingested) == 3
    assert run(lake, only=["stoplines", "motion"], echo=lambda _l: None, progress=False) == 0
    return lake, truth, turns


def test_visible_stop_lines_are_crossed_within_three_frames_of_truth(processed):
    lake, truth, _ = processed
    found = connect(lake).execute(
        "SELECT drive_id, crossing_frame FROM stopline_crossings").fetchall()
    visible = [t for t in truth if t["contrast"] >= 0.7 and not t["halts"]
               and 30 < t["crossing_frame"] < SECONDS * 30 - 10]
    assert len(visible) >= 3
    for line in visible:
        nearest = min((abs(f - line["crossing_frame"]) for d, f in found if d == line["drive_id"]),
                      default=999)
        assert nearest <= 3, (line, found)


def test_no_crossing_without_a_painted_line(processed):
    lake, truth, _ = processed
    found = connect(lake).execute(
        "SELECT drive_id, crossing_frame FROM stopline_crossings").fetchall()
    painted = {(t["drive_id"], t["crossing_frame"]) for t in truth if t["contrast"] > 0}
    for drive_id, frame in found:
        assert any(d == drive_id and abs(frame - f) <= 10 for d, f in painted), (drive_id, frame)


def test_turns_are_found_where_the_route_turns_and_nowhere_else(processed):
    lake, _, truth_turns = processed
    found = connect(lake).execute(
        "SELECT drive_id, direction, start_frame, end_frame FROM turns ORDER BY 1, 3").fetchall()
    complete = [t for t in truth_turns if t["kind"] == "turn" and t["end_frame"] is not None
                and t["end_frame"] < SECONDS * 30 - 20]
    assert {t["direction"] for t in complete} == {"left", "right"}
    assert len(found) == len(complete), (found, complete)
    for t in complete:
        drive_id, direction, start, end = min((f for f in found if f[0] == t["drive_id"]),
                                              key=lambda f: abs(f[2] - t["start_frame"]))
        assert direction == t["direction"]
        assert abs(start - t["start_frame"]) <= 15, (t, start, end)
        assert abs(end - t["end_frame"]) <= 15, (t, start, end)

