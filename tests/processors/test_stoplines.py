"""Stop-line detection on synthetic frames with exact answers [paper 4.2]."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from drivelake.ingest.profile import CameraGeometry, CameraSpec
from drivelake.processors.base import DriveContext
from drivelake.processors.calibration import HorizonEstimator
from drivelake.processors.stoplines import StopLines, TiltedProfiles

W, H = 960, 540
ROI = [355, 300, 605, 350]  # 250x50 at 960x540 = the paper's 500x100 at 1080p
ROAD = 90


def _ctx(n: int, step_m: float = 0.2, roi=ROI, geometry: dict | None = None) -> DriveContext:
    spec = CameraSpec((W, H), "scene*", stopline_box_px=roi,
                      geometry=CameraGeometry(**(geometry or {})))
    return DriveContext("P01", "P01_x", "scene", 30.0, W, H,
                        frame_ts_s=1.7e9 + np.arange(n) / 30.0, frame_dist_m=np.arange(n) * step_m,
                        frame_speed_mps=np.full(n, step_m * 30), camera_spec=spec)


def _frame(rows=(), thickness=3, angle_deg=0.0, paint=220, cols=None) -> np.ndarray:
    gray = np.full((H, W), ROAD, np.uint8)
    x = np.arange(W)
    for row in rows:
        centre = ROI[1] + row - (x - (ROI[0] + ROI[2]) / 2) * np.tan(np.radians(angle_deg))
        for c in (range(W) if cols is None else cols):
            top = int(round(centre[c] - thickness / 2))
            gray[max(0, top):max(0, top + thickness), c] = paint
    return gray


def _run(frames, ctx=None):
    proc = StopLines(ctx or _ctx(len(frames)))
    for k, gray in enumerate(frames):
        proc.frame(k, gray)
    return proc, proc.finish([(0, len(frames) - 1)])


def test_a_line_moving_down_the_roi_is_one_crossing_one_metre_after_its_last_frame():
    frames = [_frame()] * 5 + [_frame([r]) for r in range(4, 48, 4)] + [_frame()] * 15
    proc, tables = _run(frames)
    [crossing] = tables["stopline_crossings"].to_pylist()
    last = 5 + len(range(4, 48, 4)) - 1
    assert (crossing["first_frame"], crossing["last_frame"]) == (5, last)
    assert crossing["crossing_frame"] == last + 5  # 1 m at 0.2 m per frame
    assert crossing["crossing_dist_m"] == pytest.approx((last + 5) * 0.2)
    assert all(p["height"] == 1.0 and 2.5 <= p["width_px"] <= 6 for p in proc.peaks)


def test_tilted_line_is_found_at_its_angle():
    proc, _ = _run([_frame([25], angle_deg=5.0)])
    assert proc.peaks and proc.peaks[0]["angle_deg"] == pytest.approx(5.0, abs=1.0)


def test_a_line_whose_tilt_sweeps_as_the_car_turns_across_it_is_not_a_crossing():
    rows = list(range(4, 48, 4))
    sweep = [_frame([r], angle_deg=a) for r, a in zip(rows, np.linspace(0.0, 6.0, len(rows)))]
    assert _run(sweep)[1]["stopline_crossings"].num_rows == 0
    steady = [_frame([r], angle_deg=6.0) for r in rows]
    assert _run(steady)[1]["stopline_crossings"].num_rows == 1


def test_line_moving_up_or_too_short_or_standing_still_is_not_a_crossing():
    up = [_frame([r]) for r in range(46, 2, -4)]
    short = [_frame([r]) for r in (10, 20, 30, 40)]  # 4 frames
    assert _run(up)[1]["stopline_crossings"].num_rows == 0
    assert _run(short)[1]["stopline_crossings"].num_rows == 0
    still = [_frame([r]) for r in range(4, 48, 4)]
    ctx = _ctx(len(still), step_m=0.05)  # 0.5 m travelled in all: under the 1 m rule
    assert _run(still, ctx)[1]["stopline_crossings"].num_rows == 0


def test_arrows_text_and_zebra_stripes_are_rejected():
    arrow = [_frame([r], thickness=3, cols=range(470, 490)) for r in range(4, 48, 4)]  # narrow
    zebra = np.full((H, W), ROAD, np.uint8)
    for c0 in range(355, 605, 40):
        zebra[:, c0:c0 + 20] = 220  # stripes along the driving direction: no row peak
    text = [_frame([r], thickness=18) for r in range(10, 48, 4)]  # letters: too tall a band
    for frames in (arrow, [zebra] * 12, text):
        proc, tables = _run(frames)
        assert tables["stopline_crossings"].num_rows == 0


def test_a_dim_line_on_a_dark_road_is_found_but_a_trace_of_paint_is_not():
    # the profile is normalised to its own range: a worn line 30 levels above dark asphalt (as on
    # the ApolloScape frames) is a line; 8 levels (0.03 of white) is below min_contrast
    dim = [_frame([r], paint=ROAD + 30) for r in range(4, 48, 4)]
    assert _run(dim)[1]["stopline_crossings"].num_rows == 1
    trace = [_frame([r], paint=ROAD + 8) for r in range(4, 48, 4)]
    assert _run(trace)[0].peaks == []


def test_a_line_across_part_of_the_roi_only_is_not_a_line():
    half = [_frame([r], cols=range(355, 450)) for r in range(4, 48, 4)]  # 38 % of the width
    assert _run(half)[0].peaks == []
    most = [_frame([r], cols=range(355, 520)) for r in range(4, 48, 4)]  # 66 %: a worn line
    assert _run(most)[1]["stopline_crossings"].num_rows == 1


def test_roi_outside_the_frame_is_a_clear_error():
    with pytest.raises(ValueError, match="outside the 960x540 frame"):
        StopLines(_ctx(1, roi=[355, 500, 605, 600]))


def test_sheared_profiles_match_a_rotation_for_small_angles():
    tilts = TiltedProfiles((355, 300, 605, 350), H, np.array([0.0, 4.0]))
    profiles = tilts.profiles(_frame([20], angle_deg=4.0))
    assert abs(int(np.argmax(profiles[1])) - 20) <= 1 and profiles[1].max() > profiles[0].max()


@pytest.mark.parametrize("gap, crossings", [(2, 1), (3, 0)])
def test_a_chain_survives_a_gap_of_two_missed_frames_but_not_three(gap, crossings):
    down = [_frame([r]) for r in range(4, 48, 3)]  # 15 frames, rows 4..46; row 25 after 7
    frames = [_frame()] * 3 + down[:7] + [_frame()] * gap + down[7:] + [_frame()] * 15
    got = _run(frames)[1]["stopline_crossings"].to_pylist()
    # broken, neither half is a crossing: one never reaches the bottom half, the other
    # starts there
    assert len(got) == crossings
    if got:
        assert got[0]["last_frame"] == 3 + len(down) + gap - 1


def test_with_camera_geometry_the_metre_counts_from_where_the_line_was_last_seen():
    # horizon at row 226.8, 1.3 m high, 120 deg: the ROI bottom (row 350) is 2.92 m ahead and
    # row 40 of the ROI (340) 3.18 m: a line last seen there has 0.26 m more to go
    geometry = {"height_m": 1.3, "hfov_deg": 120.0, "horizon_row_px": 226.8}
    frames = [_frame()] * 5 + [_frame([r]) for r in range(4, 44, 4)] + [_frame()] * 20
    plain = _run(frames)[1]["stopline_crossings"].to_pylist()[0]
    ctx = _ctx(len(frames), geometry=geometry)
    refined = _run(frames, ctx)[1]["stopline_crossings"].to_pylist()[0]
    assert plain["last_frame"] == refined["last_frame"] == 14  # last seen at row 40
    assert plain["crossing_frame"] == 14 + 5  # 1 m at 0.2 m per frame
    assert refined["crossing_frame"] == 14 + 7  # 1.26 m


def test_with_the_bumper_distance_the_crossing_is_where_the_bumper_reaches_the_line():
    # the line is last seen at row 339, 3.21 m ahead of the camera (see above); the bumper is
    # 2.45 m ahead: 0.76 m to go, 4 frames at 0.2 m a frame
    geometry = {"height_m": 1.3, "hfov_deg": 120.0, "horizon_row_px": 226.8,
                "bumper_ahead_m": 2.45}
    frames = [_frame()] * 5 + [_frame([r]) for r in range(4, 44, 4)] + [_frame()] * 20
    ctx = _ctx(len(frames), geometry=geometry)
    got = _run(frames, ctx)[1]["stopline_crossings"].to_pylist()[0]
    assert got["last_frame"] == 14 and got["crossing_frame"] == 14 + 4  # 0.78 m: 4 frames


def _road_frame(horizon_px: float, rng) -> np.ndarray:
    """Two lane edges and a curb line meeting at (480, horizon_px), over a noisy road."""
    gray = rng.normal(90, 6, (H, W)).clip(0, 255).astype(np.uint8)
    for x_bottom in (120, 700, 900):
        cv2.line(gray, (x_bottom, H - 1), (480, int(horizon_px)), 230, 3)
    gray[: int(horizon_px)] = 170  # sky hides the lines' far ends
    return gray


def test_the_horizon_is_estimated_from_where_the_road_edges_meet():
    rng = np.random.default_rng(0)
    est = HorizonEstimator(bottom_px=H, every_n=1)
    for _ in range(10):
        est.add(_road_frame(231.0, rng))
    assert est.row_px() == pytest.approx(231.0, abs=2.0)
    assert HorizonEstimator(H).row_px() is None  # nothing seen: no estimate


def test_without_a_horizon_in_the_profile_the_crossing_uses_the_estimated_one():
    rng = np.random.default_rng(1)
    frames = ([_road_frame(226.8, rng)] * 5
              + [np.maximum(_frame([r]), _road_frame(226.8, rng)) for r in range(4, 44, 4)]
              + [_road_frame(226.8, rng)] * 20)
    ctx = _ctx(len(frames), geometry={"height_m": 1.3, "hfov_deg": 120.0, "bumper_ahead_m": 2.45})
    proc = StopLines(ctx)
    proc._horizon.every_n = 1
    for k, gray in enumerate(frames):
        proc.frame(k, gray)
    got = proc.finish([(0, len(frames) - 1)])["stopline_crossings"].to_pylist()
    assert [c["crossing_frame"] for c in got] == [14 + 4]


def _ground_line_frames(width_m: float, geometry: dict) -> list[np.ndarray]:
    """A painted band `width_m` deep on the ground moving down the ROI, drawn as thick as the
    camera's geometry makes it at each row (a near line spans more rows than a far one)."""
    focal_px = (W / 2) / np.tan(np.radians(geometry["hfov_deg"] / 2))
    below = lambda row: ROI[1] + row - geometry["horizon_row_px"]  # noqa: E731
    frames = [_frame()] * 5
    for row in range(4, 44, 4):
        thickness = width_m * below(row) ** 2 / (focal_px * geometry["height_m"])
        frames.append(_frame([row], thickness=max(1, int(round(thickness)))))
    return frames + [_frame()] * 20


def test_with_camera_geometry_a_near_line_may_be_as_thick_as_its_ground_width_makes_it():
    """A 0.3 m line seen from 1.3 m up at 120 deg spans 5 rows at the ROI's top and 11 near its
    bottom (at 540 rows), past the paper's 12 px at 1080p: without the geometry the chain stops
    in the top half and there is no crossing; with it the line is followed to the bottom. A
    1.2 m band (wider than any stop line) is not a line either way."""
    geometry = {"height_m": 1.3, "hfov_deg": 120.0, "horizon_row_px": 226.8}
    line = _ground_line_frames(0.3, geometry)
    assert _run(line)[1]["stopline_crossings"].num_rows == 0
    [got] = _run(line, _ctx(len(line), geometry=geometry))[1]["stopline_crossings"].to_pylist()
    assert got["last_frame"] == 14
    band = _ground_line_frames(1.2, geometry)
    assert _run(band, _ctx(len(band), geometry=geometry))[1]["stopline_crossings"].num_rows == 0
