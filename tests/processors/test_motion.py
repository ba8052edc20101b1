"""Self-motion signals and turns on synthetic flow with exact answers [paper 4.3]."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.ingest.profile import camera_section
from drivelake.processors.base import DriveContext
from drivelake.processors.motion import Motion, block_signals

W, H = 960, 540
SPEC = camera_section("scene", {"size_px": [W, H], "motion": {"rows_px": [100, 420]},
                                  "camera": {"hfov_deg": 120.0}})
FPS = 30.0


def _ctx(n: int, speed_mps: float = 8.0) -> DriveContext:
    return DriveContext("P01", "P01_x", "scene", FPS, W, H,
                        frame_ts_s=1.7e9 + np.arange(n) / FPS,
                        frame_dist_m=np.arange(n) * speed_mps / FPS,
                        frame_speed_mps=np.full(n, speed_mps),
                        camera_spec=SPEC)


def _texture(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    import cv2

    noise = rng.uniform(0, 255, (H // 8, (W + 4000) // 8)).astype(np.uint8)
    return cv2.resize(noise, ((W + 4000), H), interpolation=cv2.INTER_CUBIC)


def test_block_signals_of_a_uniform_pan_and_of_an_expansion():
    pan = np.full((160, 480), 3.0)
    assert block_signals(pan) == pytest.approx((3.0, 6.0))
    x = np.linspace(-1, 1, 480)[None, :].repeat(160, axis=0)
    m1, m2 = block_signals(4.0 * x)  # radial: left flows left, right flows right
    assert abs(m1) < 0.2 and m2 > 4.0
    assert block_signals(np.zeros((160, 480))) == (0.0, 0.0)


def test_a_sideways_sliding_view_gives_m1_equal_to_the_shift_and_left_is_positive():
    tex = _texture()
    proc = Motion(_ctx(20))
    for k in range(20):
        # the view moves right
        proc.frame(k, np.ascontiguousarray(tex[:, 2000 - 6 * k: 2000 - 6 * k + W]))
    m1 = np.array([proc.m1[k] for k in range(1, 20)])
    assert np.median(m1) == pytest.approx(6.0, abs=0.6)
    table = proc.finish([(0, 19)])["motion"].to_pylist()
    assert table[5]["yaw_rate_dps"] > 0  # scene sliding right = turning left


def _fed_motion(yaw_dps: np.ndarray, speed_mps: float) -> Motion:
    """A Motion processor whose per-frame M1 is what this yaw-rate track would produce."""
    proc = Motion(_ctx(len(yaw_dps), speed_mps))
    m1 = np.tan(np.radians(yaw_dps / FPS)) * proc.focal_px
    proc.m1 = {k: float(v) for k, v in enumerate(m1)}
    proc.m2 = {k: abs(float(v)) for k, v in enumerate(m1)}
    return proc


def _turn_motion(n: int, peak_dps: float, speed_mps: float = 8.0, width_s: float = 1.2) -> Motion:
    t = np.arange(n) / FPS
    return _fed_motion(peak_dps * np.exp(-0.5 * ((t - t[n // 2]) / width_s) ** 2), speed_mps)


def test_a_left_turn_peak_is_one_turn_with_start_peak_end():
    n = 300
    [turn] = _turn_motion(n, 25.0).finish([(0, n - 1)])["turns"].to_pylist()
    assert turn["direction"] == "left" and abs(turn["peak_frame"] - n // 2) <= 2
    assert turn["start_frame"] < n // 2 - 30 and turn["end_frame"] > n // 2 + 30
    assert turn["span_m"] >= 4.5


def test_right_turns_are_negative_and_gentle_curves_or_crawling_are_not_turns():
    n = 300
    [turn] = _turn_motion(n, -25.0).finish([(0, n - 1)])["turns"].to_pylist()
    assert turn["direction"] == "right"
    assert _turn_motion(n, 3.0).finish([(0, n - 1)])["turns"].num_rows == 0  # a road curve
    assert _turn_motion(n, 25.0, speed_mps=1.0).finish([(0, n - 1)])["turns"].num_rows == 0


def test_a_bend_that_peaks_like_a_turn_but_turns_the_car_by_15_deg_is_not_a_turn():
    """5 deg/s at the peak (height 0.25, the paper's least) over a 1.2 s wide hump at 3 m/s:
    15 deg of heading on a tight arc, under the 20 deg a turn needs; the same hump at 25 deg/s
    turns the car by 75 deg."""
    n = 300
    assert _turn_motion(n, 5.2, speed_mps=3.0).finish([(0, n - 1)])["turns"].num_rows == 0
    bend = _turn_motion(n, 5.2, speed_mps=3.0)
    bend.params["min_heading_change_deg"] = 0.0  # the paper's criteria alone call it a turn
    [turn] = bend.finish([(0, n - 1)])["turns"].to_pylist()
    assert turn["heading_change_deg"] == pytest.approx(15.0, abs=2.0)
    [turn] = _turn_motion(n, 25.0).finish([(0, n - 1)])["turns"].to_pylist()
    assert turn["heading_change_deg"] == pytest.approx(75.0, abs=4.0)


def test_a_long_gentle_arc_is_a_bend_and_the_same_heading_change_on_a_tight_arc_a_turn():
    """A 2.5 s wide hump of 8 deg/s turns the car by ~50 deg: at 15 m/s over ~110 m (an
    effective radius over 60 m, a road's bend), at 3 m/s over ~32 m (38 m: a junction's turn)."""
    n = 600
    assert _turn_motion(n, 8.0, speed_mps=15.0, width_s=2.5).finish(
        [(0, n - 1)])["turns"].num_rows == 0
    unlimited = _turn_motion(n, 8.0, speed_mps=15.0, width_s=2.5)
    unlimited.params["max_turn_radius_m"] = 1e9
    [bend] = unlimited.finish([(0, n - 1)])["turns"].to_pylist()
    assert bend["heading_change_deg"] == pytest.approx(49.0, abs=3.0) and bend["span_m"] > 80
    [turn] = _turn_motion(n, 8.0, speed_mps=3.0, width_s=2.5).finish(
        [(0, n - 1)])["turns"].to_pylist()
    assert turn["heading_change_deg"] == pytest.approx(49.0, abs=3.0) and turn["span_m"] < 40


def test_unknown_parameter_in_profile_is_refused():
    with pytest.raises(ValueError, match=r"\[processors.motion\] unknown parameter"):
        Motion(_ctx(2), {"smooth_frame": 9})


def test_peak_speed_comes_from_the_odometer_not_the_late_overlay_reading():
    from drivelake.processors.motion import odometer_speed_mps

    ctx = _ctx(100, speed_mps=6.0)
    ctx.frame_speed_mps[:] = 0.0  # the overlay still shows the halt it has not caught up with
    assert odometer_speed_mps(ctx, 50) == pytest.approx(6.0)
    ctx.frame_dist_m[:] = np.nan  # no odometer: the reading is all there is
    assert odometer_speed_mps(ctx, 50) == 0.0


def _two_piece_motion(n: int, gap_s: float, speed_mps: float, peaks_dps=(25.0, 25.0)) -> Motion:
    """Two yaw-rate humps `gap_s` apart (centre to centre) at a constant speed."""
    t = np.arange(n) / FPS
    centre = t[n // 2]
    yaw_dps = sum(p * np.exp(-0.5 * ((t - c) / 0.6) ** 2)
                  for p, c in zip(peaks_dps, (centre - gap_s / 2, centre + gap_s / 2), strict=True))
    return _fed_motion(yaw_dps, speed_mps)


def test_a_turn_taken_in_two_pieces_close_together_is_one_turn():
    n = 400
    [turn] = _two_piece_motion(n, 4.0, 2.5).finish([(0, n - 1)])["turns"].to_pylist()
    assert turn["direction"] == "left"
    assert turn["start_frame"] < n // 2 - 20 - 10 and turn["end_frame"] > n // 2 + 20 + 10
    # the same two humps 4 s apart at 8 m/s are 32 m apart: two turns
    assert _two_piece_motion(n, 4.0, 8.0).finish([(0, n - 1)])["turns"].num_rows == 2
    # opposite sides are never merged
    opposite = _two_piece_motion(n, 4.0, 2.5, (25.0, -25.0)).finish([(0, n - 1)])["turns"]
    assert [t["direction"] for t in opposite.to_pylist()] == ["left", "right"]


def test_matched_features_measure_a_big_slide_despite_a_burned_in_overlay():
    from drivelake.processors.feature_motion import FeatureShifts, column_signals

    world = _texture(3)
    before, after = world[:, 1000:1000 + W].copy(), world[:, 1000 - 150:1000 - 150 + W].copy()
    for frame in (before, after):  # the same burned-in clock on both: it must not count
        frame[20:60, 20:300] = 0
        frame[28:52, 30:290:12] = 255
    features = FeatureShifts()
    x_px, dx_px = features.shifts(features.describe(before), features.describe(after))
    m1, m2 = column_signals(x_px, dx_px, W, 12)
    assert m1 == pytest.approx(150.0, abs=1.0)  # the view slid right: a left turn
    assert m2 == pytest.approx(300.0, abs=3.0)  # |+150| + |+150| on each mirrored pair


def test_sparse_frames_take_their_own_time_steps_for_the_yaw_rate():
    world = _texture(4)
    stamps = 1.7e9 + np.array([0.0, 1.0, 2.0, 12.0, 13.0])  # a 10 s gap, as when stopped
    ctx = DriveContext("P01", "P01_x", "scene", 1.0, W, H, stamps, 5.0 * (stamps - stamps[0]),
                       np.full(5, 5.0), camera_section("scene", {
                           "size_px": [W, H], "motion": {"rows_px": [100, 420]},
                           "camera": {"hfov_deg": 90.0}}))
    motion = Motion(ctx)
    for k in range(5):
        motion.frame(k, np.ascontiguousarray(world[:, 1000 + 60 * k:1000 + 60 * k + W]))
    yaw = motion.finish([(0, 4)])["motion"].column("yaw_rate_dps").to_numpy()
    per_step = np.degrees(np.arctan(-60.0 / (W / 2)))  # the view slid left 60 px: right turn
    assert yaw == pytest.approx([per_step, per_step, per_step / 10, per_step], abs=0.3)


def test_heading_change_integrates_the_yaw_rate_over_the_frames_between():
    from drivelake.processors.motion import heading_change_deg

    frames = np.arange(31)
    assert heading_change_deg(frames, np.full(31, -90.0), 30.0) == pytest.approx(90.0)
    sparse = np.arange(0, 31, 3)  # every 3rd frame: each rate holds for 3 frames
    assert heading_change_deg(sparse, np.full(len(sparse), 45.0), 30.0) == pytest.approx(45.0)
    with_gap = np.full(31, 90.0)
    with_gap[10:20] = np.nan
    assert heading_change_deg(frames, with_gap, 30.0) == pytest.approx(60.0)
