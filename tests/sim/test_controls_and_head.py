"""Signs, signals, their truth bounds, and the rendered driver's head follow the geometry."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.sim.cabin import CabinRenderer
from drivelake.sim.head import FACES, Look, head_mesh, projected, render_head, rotation
from drivelake.sim.layout import stop_sign_xy
from drivelake.sim.optics import windscreen_for
from drivelake.sim.scene import (
    STOP_SIGN_HEIGHT_M,
    SceneCamera,
    SceneRenderer,
    signal_in_view,
    stop_sign_in_view,
)
from drivelake.sim.truth import entry_exit, signage_box_rows
from drivelake.sim.world import STRAIGHT_ROUTE, Intersection, Motion, assign_controls

CAMERA = SceneCamera(960, 540)


def _red_share(frame: np.ndarray, cols: slice, rows: slice) -> float:
    b, g, r = (frame[rows, cols, i].astype(int) for i in range(3))
    return float(np.mean((r > 150) & (r > g + 80) & (r > b + 80)))


def _pose_at(odometer_m: float):
    """Camera pose on the default straight route (heading north from the origin)."""
    return STRAIGHT_ROUTE.pose(odometer_m)


def test_a_stop_sign_shows_right_of_centre_until_it_leaves_the_view():
    sign = Intersection("S", 50.0, 58.0, True, 1.0, "stop_sign")
    renderer = SceneRenderer(CAMERA, np.random.default_rng(0), [sign])
    right = slice(480, 960)
    upper = slice(0, CAMERA.hood_row_px)
    near = renderer.render(50.0 - 0.3 - 4.0)  # sign 4 m ahead
    assert _red_share(near, right, upper) > 0.003
    assert _red_share(near, slice(0, 480), upper) == 0.0
    gone = renderer.render(50.0 - 0.3 - 1.2)  # 1.2 m ahead: beside the car
    assert not stop_sign_in_view(CAMERA, _pose_at(50.0 - 0.3 - 1.2), sign)[0]
    assert _red_share(gone, right, upper) == 0.0


def test_a_signal_shows_its_state_and_leaves_the_view_at_the_top():
    light = Intersection("L", 50.0, 58.0, True, 1.0, "traffic_light")
    renderer = SceneRenderer(CAMERA, np.random.default_rng(0), [light])
    red = renderer.render(58.0 - 12.0, frozenset({"L"}))
    green = renderer.render(58.0 - 12.0)
    top = slice(0, int(CAMERA.horizon_px))
    assert _red_share(red, slice(0, 960), top) > _red_share(green, slice(0, 960), top) + 1e-4
    head = light.approach_point(58.0)
    assert signal_in_view(CAMERA, _pose_at(58.0 - 12.0), head)[0]
    assert not signal_in_view(CAMERA, _pose_at(58.0 - 3.0), head)[0]


def _motion(speed_mps: float, n: int = 400, fps: float = 10.0) -> Motion:
    t = np.arange(n) / fps
    return Motion(fps, t, speed_mps * t, np.full(n, speed_mps), np.zeros(n))


def test_stop_sign_truth_entry_is_the_first_frame_out_of_view_and_exit_30_m_on():
    motion = _motion(10.0)  # 1 m per frame
    x = Intersection("S", 150.0, 158.0, False, 1.0, "stop_sign")
    entry, exit_frame = entry_exit(motion, x, CAMERA)
    seen = stop_sign_in_view(CAMERA, motion.pose(), x)
    assert seen[entry - 1] and not seen[entry:].any()
    assert exit_frame == entry + 30


def test_signal_truth_uses_the_line_when_painted_else_15_m_before_passing():
    motion = _motion(10.0)
    with_line = Intersection("L", 150.0, 158.0, False, 1.0, "traffic_light")
    no_line = Intersection("L", 150.0, 158.0, False, 0.0, "traffic_light")
    entry_line, exit_line = entry_exit(motion, with_line, CAMERA)
    entry_pass, exit_pass = entry_exit(motion, no_line, CAMERA)
    assert motion.odometer_m[entry_line] + 2.8 >= 150.0 > motion.odometer_m[entry_line - 1] + 2.8
    assert exit_line == exit_pass and exit_pass - entry_pass == 30  # 15 m either side of passing
    none = Intersection("N", 150.0, 158.0, False, 1.0, "none")
    assert entry_exit(motion, none, CAMERA) == (None, None)


def test_controls_follow_the_halts():
    xs = [Intersection(f"I{k}", 10.0 * k, 10.0 * k + 8, k % 2 == 0, 1.0) for k in range(40)]
    got = assign_controls(np.random.default_rng(0), xs)
    assert {x.control for x in got if x.halts} == {"stop_sign", "traffic_light"}
    assert {x.control for x in got if not x.halts} == {"traffic_light", "none"}


NOSE_TIP = 1  # MediaPipe's landmark


def _nose_px(yaw_deg: float, pitch_deg: float = 0.0, look: Look = Look()) -> np.ndarray:
    return projected(head_mesh(look).vertices[NOSE_TIP:NOSE_TIP + 1],
                     rotation(yaw_deg, pitch_deg), 200)[0][0]


@pytest.mark.parametrize("face", FACES)
@pytest.mark.parametrize("yaw_deg", [30.0, 60.0])
def test_a_head_turned_to_the_drivers_left_shows_its_nose_to_image_right(face, yaw_deg):
    look = Look(face)
    front, left, right = (_nose_px(y, look=look) for y in (0.0, yaw_deg, -yaw_deg))
    assert left[0] > front[0] + 20 > right[0] + 40
    image, alpha = render_head(200, yaw_deg, look=look)
    x, y = np.floor(left).astype(int)
    assert alpha[y, x] > 0.5  # the nose is drawn where it projects (at 60 deg, on the outline)


def test_a_raised_chin_shows_the_nose_higher():
    assert _nose_px(0.0, 20.0)[1] < _nose_px(0.0, 0.0)[1] - 10 < _nose_px(0.0, -20.0)[1] - 20


def test_a_turned_away_head_shows_hair_only():
    image, alpha = render_head(200, 180.0)
    skull = (alpha > 0.5)[:100]  # above the ears: no neck
    assert image[:100][skull].mean() < 40


def test_the_cabin_camera_offset_turns_the_straight_ahead_head():
    offset = CabinRenderer(640, 360, np.random.default_rng(0), camera_offset_deg=25.0, light=1.0)
    plain = CabinRenderer(640, 360, np.random.default_rng(0), camera_offset_deg=0.0, light=1.0)
    assert np.abs(offset.render(0.0).astype(int) - plain.render(25.0).astype(int)).max() <= 1


def test_several_arrays_truth_enters_at_the_near_array_and_exits_past_the_last():
    motion = _motion(10.0)
    x = Intersection("L", 150.0, 158.0, False, 0.0, "traffic_light", (152.0, 168.0))
    entry, exit_frame = entry_exit(motion, x, CAMERA)
    near = signal_in_view(CAMERA, motion.pose(), x.approach_point(152.0))
    far = signal_in_view(CAMERA, motion.pose(), x.approach_point(168.0))
    assert near[entry - 1] and not near[entry]
    far_pass = next(k for k in range(1, motion.n_frames) if far[k - 1] and not far[k])
    assert motion.odometer_m[exit_frame] >= motion.odometer_m[far_pass] + 2.5
    assert motion.odometer_m[exit_frame - 1] < motion.odometer_m[far_pass] + 2.5


def test_half_the_signalised_intersections_get_near_and_far_arrays():
    from drivelake.sim.world import assign_light_arrays

    xs = [Intersection(f"I{k}", 10.0 * k, 10.0 * k + 8, False, 1.0, "traffic_light")
          for k in range(40)] + [Intersection("S", 500.0, 508.0, True, 1.0, "stop_sign")]
    got = assign_light_arrays(np.random.default_rng(1), xs)
    counts = [len(x.arrays_m) for x in got[:-1]]
    assert set(counts) == {1, 2} and got[-1].arrays_m == ()
    two = next(x for x in got if len(x.arrays_m) == 2)
    assert two.arrays_m == (two.stop_line_m + 2.0, two.far_edge_m + 2.0)


def test_true_scans_are_the_runs_beyond_20_deg_with_their_peak_and_intersection():
    from drivelake.sim.truth import scan_rows

    fps = 10.0
    t = np.arange(200) / fps
    yaw = np.zeros(200)
    yaw[50:60] = np.linspace(25, 45, 10)  # 10 frames left, peak at frame 59
    yaw[100:103] = -30.0  # 3 frames: too short
    yaw[150:170] = -np.concatenate([np.linspace(21, 70, 10), np.linspace(70, 21, 10)])
    x = Intersection("L", 61.0, 68.0, False, 1.0, "traffic_light")
    motion = Motion(fps, t, 4.0 * t, np.full(200, 4.0), yaw, [x])  # the line is crossed at 146
    rows = scan_rows(motion, {"drive_id": "d"})
    assert [(r["direction"], r["start_frame"], r["peak_frame"], r["end_frame"]) for r in rows] == [
        ("left", 50, 59, 59), ("right", 150, 159, 169)]
    assert rows[0]["mark_id"] is None and rows[1]["mark_id"] == "L"  # 87 vs 13 frames away
    assert rows[1]["peak_yaw_deg"] == pytest.approx(-70.0)


def test_the_head_glances_down_at_the_instruments_now_and_then():
    from drivelake.sim.world import head_pitch_track

    t = np.arange(0, 60, 1 / 30)
    pitch = head_pitch_track(np.random.default_rng(0), t)
    down = pitch < -8.0
    starts = np.flatnonzero(down[1:] & ~down[:-1])
    assert 4 <= len(starts) <= 12  # one every 5-12 s
    assert pitch.min() < -10 and np.median(np.abs(pitch)) < 2


def test_a_head_pitched_down_shows_its_face_lower():
    level, mask_level = render_head(200, 0.0, 0.0)
    down, mask_down = render_head(200, 0.0, -20.0)

    def rows(img, alpha):
        m = alpha > 0.5
        bright = img.mean(axis=2) > np.percentile(img[m].mean(axis=1), 60)
        return np.nonzero(m & bright)[0].mean()

    assert rows(down, mask_down) > rows(level, mask_level) + 3


def test_passing_is_the_last_exit_from_view_near_the_intersection_not_an_early_glimpse():
    from drivelake.sim.truth import passed_frame

    motion = _motion(10.0)  # 1 m per frame; the node (x = -1.8, y = 158) is closest at 158
    x = Intersection("S", 150.0, 158.0, False, 1.0, "stop_sign")
    in_view = np.zeros(motion.n_frames, bool)
    in_view[0:3] = True  # a glimpse 150 m out, during some earlier turn
    in_view[60:149] = True
    assert passed_frame(motion, x, in_view) == 149


def test_signage_boxes_are_where_the_sign_is_drawn_and_grow_as_it_nears():
    x = Intersection("S", 150.0, 158.0, False, 1.0, "stop_sign")
    motion = Motion(10.0, np.arange(400) / 10.0, np.arange(400) * 1.0, np.full(400, 10.0),
                    np.zeros(400), intersections=[x])
    rows = signage_box_rows(motion, CAMERA, {"drive_id": "d"})
    seen = stop_sign_in_view(CAMERA, motion.pose(), x)
    assert [r["frame"] for r in rows] == list(np.flatnonzero(seen))
    heights = [r["y1_px"] - r["y0_px"] for r in rows]
    assert heights[-1] > 5 * heights[0] and {r["class"] for r in rows} == {"stop sign"}
    frame_no = rows[len(rows) // 2]["frame"]
    box = rows[len(rows) // 2]
    frame = SceneRenderer(CAMERA, np.random.default_rng(0), [x]).render(float(frame_no))
    inside = frame[int(box["y0_px"]):int(box["y1_px"]) + 1, int(box["x0_px"]):int(box["x1_px"]) + 1]
    outside = frame[int(box["y1_px"]) + 3:int(box["y1_px"]) + 12,
                    int(box["x0_px"]):int(box["x1_px"])]
    whole = (slice(None), slice(None))
    assert _red_share(inside, *whole) > 0.3 > _red_share(outside, *whole)


def test_a_stop_sign_at_night_returns_the_headlights_and_the_sky_stays_dark():
    """Night (ambient 0.15, beams 0.85): the sign's red face 20 m ahead keeps most of its day
    colour, 80 m ahead it is dimmer (the beams' light falls with the square of the distance),
    and a wall beside it stays dark."""
    from drivelake.sim.lighting import Lighting

    sign = Intersection("S", 120.0, 128.0, True, 1.0, "stop_sign")
    night = Lighting("night", 0.15, 0.85, 0.0, 0.0, 0.0)
    day_r = SceneRenderer(CAMERA, np.random.default_rng(0), [sign])
    night_r = SceneRenderer(CAMERA, np.random.default_rng(0), [sign], lighting=night)

    def face_red(renderer, ahead_m):
        pose = renderer.pose(120.0 - 0.3 - ahead_m)
        u, v, _z = (int(a) for a in CAMERA.project(pose, stop_sign_xy(sign), STOP_SIGN_HEIGHT_M))
        return float(renderer.render(120.0 - 0.3 - ahead_m)[v, u + 1, 2])

    sky = (night_r.render(90.0)[5, 5].astype(float), day_r.render(90.0)[5, 5].astype(float))
    assert (sky[0] < 0.3 * sky[1]).all()
    assert face_red(night_r, 20.0) > 0.8 * face_red(day_r, 20.0)
    assert face_red(night_r, 80.0) < 0.6 * face_red(day_r, 80.0)
    assert night.retroreflected(80.0) == pytest.approx(0.15 + 0.85 * (30 / 80) ** 2)
    assert night.retroreflected(20.0) == 1.0 and Lighting().retroreflected(80.0) == 1.0


def test_the_suns_glare_is_drawn_by_day_and_at_dusk_never_at_night():
    """A windscreen's veil is the sun's: over 200 drives with glare on every one, a night drive
    has none, and its wipers are drawn as they would be by day."""
    for seed in range(200):
        day = windscreen_for(np.random.default_rng(seed), 1.0, 0.5, sun_up=True)
        night = windscreen_for(np.random.default_rng(seed), 1.0, 0.5, sun_up=False)
        assert 0.35 <= day.glare <= 0.7
        assert night.glare == 0.0
        assert night.wiper_period_s == day.wiper_period_s
