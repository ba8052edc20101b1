"""The simulator's truth agrees with its own geometry, and it stays independent of processors."""

from __future__ import annotations

import ast
import datetime as dt
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from pyproj import Geod

from drivelake.ingest.profile import load_profile
from drivelake.sim.drive import DriveSpec, profile_toml
from drivelake.sim.overlay import OverlayStyle
from drivelake.sim.scene import STOP_LINE_DEPTH_M, SceneCamera, SceneRenderer
from drivelake.sim.world import (
    BUMPER_AHEAD_M,
    Intersection,
    Route,
    crossing_frame,
    gps_fixes,
    halt_intervals,
    simulate_motion,
)

SIM = Path(__file__).resolve().parents[2] / "sim"


def _spec(size=(960, 540)) -> DriveSpec:
    return DriveSpec("P01", "drive_01", dt.datetime(2026, 5, 4, 8, 0, 0, 500000), "UTC", 10, 30,
                     size, OverlayStyle(), Route(42.0, -71.0, 30.0), 1)


def test_stop_line_shows_in_the_profile_roi_rows_the_geometry_predicts(tmp_path):
    spec = _spec()
    (tmp_path / "profile.toml").write_text(profile_toml(spec))
    x0, y0, x1, y1 = (round(v) for v in
                      load_profile(tmp_path / "profile.toml").cameras["scene"].stopline_box_px)
    camera = SceneCamera(*spec.scene_size)
    line = Intersection("m", stop_line_m=50.0, centre_m=58.0, halts=False, stop_line_contrast=1.0)
    renderer = SceneRenderer(camera, np.random.default_rng(0), [line])
    mid_row = (y0 + y1) / 2
    ahead_m = camera.distance_of_row(mid_row)
    gray = renderer.render(50.0 - ahead_m).mean(axis=2)
    profile = gray[y0:y1, x0:x1].mean(axis=1)
    near_row = int(round(mid_row)) - y0  # the line's near edge
    far_row = max(0, int(np.ceil(camera.row_of_distance(ahead_m + STOP_LINE_DEPTH_M))) - y0)
    assert far_row < near_row - 1
    painted, road = profile[far_row:near_row].mean(), profile[near_row + 2:].mean()
    assert painted > road + 50
    # the line reaches the bottom of the ROI just before the bumper crosses it
    assert camera.distance_of_row(y1) > BUMPER_AHEAD_M


def test_truth_crossing_frame_is_when_the_bumper_reaches_the_line():
    rng = np.random.default_rng(4)
    motion = simulate_motion(rng, 40.0, 30.0, "x")
    for x in motion.intersections:
        k = crossing_frame(motion, x.stop_line_m)
        if 0 < k < motion.n_frames:
            assert motion.odometer_m[k] + BUMPER_AHEAD_M >= x.stop_line_m
            assert motion.odometer_m[k - 1] + BUMPER_AHEAD_M < x.stop_line_m


def test_halts_happen_just_before_stop_lines_marked_as_halting():
    rng = np.random.default_rng(11)
    motion = simulate_motion(rng, 60.0, 30.0, "x")
    halts = halt_intervals(motion)
    halting = [x for x in motion.intersections
               if x.halts and x.stop_line_m < motion.odometer_m[-1] + BUMPER_AHEAD_M + 2]
    assert halting and len(halts) >= len(halting) - 1
    for first, _last in halts[1:] if motion.speed_mps[0] == 0 else halts:
        gap_m = min(x.stop_line_m for x in halting if x.stop_line_m > motion.odometer_m[first]) \
            - (motion.odometer_m[first] + BUMPER_AHEAD_M)
        assert 0.5 < gap_m < 1.5


def test_gps_fixes_every_two_seconds_with_metre_noise():
    rng = np.random.default_rng(2)
    motion = simulate_motion(rng, 120.0, 10.0, "x")
    route = Route(42.0, -71.0, 0.0)
    fixes = gps_fixes(rng, motion, route, dt.datetime(2026, 5, 4, tzinfo=dt.UTC))
    gaps = np.diff([f["ts_utc"].timestamp() for f in fixes])
    assert 1.6 < gaps.min() and gaps.max() < 2.4 and abs(gaps.mean() - 2.0) < 0.1
    x_m, y_m, _ = motion.path.pose(np.array([f["true_odometer_m"] for f in fixes]))
    true_lat, true_lon = route.lat_lon(x_m, y_m)
    err_m = np.asarray(Geod(ellps="WGS84").inv(true_lon, true_lat, [f["lon"] for f in fixes],
                                               [f["lat"] for f in fixes])[2])
    assert np.median(err_m) < 4 and err_m.max() < 31


def test_same_seed_same_truth(tmp_path):
    from drivelake.sim.cohort import simulate

    a = simulate(tmp_path / "a", seed=5, size=(320, 180), duration_s=2.0)
    b = simulate(tmp_path / "b", seed=5, size=(320, 180), duration_s=2.0)
    assert a["frames"] == b["frames"] and a["waypoints"] == b["waypoints"]
    assert pq.read_table(tmp_path / "a/truth/frames.parquet").num_rows == 2 * 60


def test_simulator_imports_no_processor_or_sql_code():
    for path in SIM.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert name.split(".")[0] not in {"processors", "sql", "ingest", "explorer"}, \
                    f"{path.name} imports {name}"


def test_presets_change_paint_and_gps_but_not_the_default():
    from drivelake.sim.presets import PRESETS
    from drivelake.sim.world import plan_intersections

    def lines(name):
        return [x.stop_line_contrast for x in
                plan_intersections(np.random.default_rng(3), 40_000.0, "x", PRESETS[name])[1]]

    easy, default, hard = lines("easy"), lines("default"), lines("hard")
    assert set(easy) == {1.0}
    assert np.mean(hard) < np.mean(default) - 0.15 and 0.0 in hard
    assert lines("default") == [x.stop_line_contrast for x in
                                plan_intersections(np.random.default_rng(3), 40_000.0, "x")[1]]
