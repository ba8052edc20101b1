"""Other road users keep clear of the ego, and a lead car holds it back at a red light."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drivelake.sim.presets import PRESETS
from drivelake.sim.traffic import CAR_LENGTH_M, plan_traffic
from drivelake.sim.world import (
    BUMPER_AHEAD_M,
    HALT_BEFORE_LINE_M,
    assign_controls,
    assign_leads,
    drive_route,
    halt_at,
    plan_drive,
)


@pytest.fixture(scope="module", params=[1, 2, 3, 4])
def drive_with_traffic(request):
    seed = request.param
    plan = plan_drive(np.random.default_rng(seed), 90.0, "x", PRESETS["default"])
    xs = assign_leads(np.random.default_rng(seed + 50),
                      assign_controls(np.random.default_rng(seed + 20), plan.intersections), 1.0)
    motion = drive_route(np.random.default_rng(seed), replace(plan, intersections=xs), 90.0, 10.0)
    return motion, plan_traffic(np.random.default_rng(seed + 90), motion)


def test_leads_wait_only_at_red_lights_and_hold_the_ego_back(drive_with_traffic):
    motion, traffic = drive_with_traffic
    for x in motion.intersections:
        assert (x.lead_gap_m > 0) == (x.halts and x.control == "traffic_light")
        halt = halt_at(motion, x)
        if x.lead_gap_m and halt:
            bumper_gap_m = x.stop_line_m - (motion.odometer_m[halt[0]] + BUMPER_AHEAD_M)
            assert bumper_gap_m == pytest.approx(HALT_BEFORE_LINE_M + x.lead_gap_m, abs=0.1)
            assert bumper_gap_m - HALT_BEFORE_LINE_M > CAR_LENGTH_M + 1.5  # room for the lead car


def test_nobody_comes_within_a_car_length_of_the_ego(drive_with_traffic):
    motion, traffic = drive_with_traffic
    px, py, _ = motion.pose()
    for mover in traffic.movers:
        for k in range(0, motion.n_frames, 2):
            at = mover.at(float(motion.t_s[k]))
            if at is not None:
                d = math.hypot(at[0] - px[k], at[1] - py[k])
                assert d > BUMPER_AHEAD_M + 1.0, (mover, k, d)


def test_pedestrians_cross_only_while_the_ego_stands(drive_with_traffic):
    motion, traffic = drive_with_traffic
    for mover in (m for m in traffic.movers if m.kind == "pedestrian"):
        start = int(np.searchsorted(motion.t_s, mover.t0_s))
        assert motion.speed_mps[start] == 0.0


def test_the_lead_car_pulls_away_before_the_ego_moves():
    from drivelake.sim.traffic import Mover

    lead = Mover("car", 0.0, 0.0, 0.0, 12.0, 0.0, 30.0, (0, 0, 0), accel_mps2=2.0, go_s=10.0)
    assert lead.at(5.0) == (0.0, 0.0) and lead.at(10.0) == (0.0, 0.0)
    assert lead.at(12.0)[0] == pytest.approx(4.0)  # 0.5 * 2 * 2^2
    assert lead.at(17.0)[0] == pytest.approx(36.0 + 12.0)  # 6 s ramp to 12 m/s, then 1 s on


def test_road_user_truth_boxes_bound_what_is_drawn(drive_with_traffic):
    """Rendered with and without the other road users, the pixels that differ visibly (by more
    than 8 of 255: a photograph's faint, mostly clear rim is not the car) lie inside the union
    of the truth boxes (give or take 2 px of antialiased edge), and each box holds drawn
    pixels: it bounds the opaque pixels of the photograph, not its rectangle."""
    from drivelake.sim.scene import SceneCamera, SceneRenderer

    motion, traffic = drive_with_traffic
    camera = SceneCamera(480, 270, 1.3, 100.0)
    with_users = SceneRenderer(camera, np.random.default_rng(0), [], motion.path, traffic)
    without = SceneRenderer(camera, np.random.default_rng(0), [], motion.path, None)
    checked = 0
    for k in range(0, motion.n_frames, 37):
        odo, t_s = float(motion.odometer_m[k]), float(motion.t_s[k])
        boxes = with_users.road_users(odo, t_s)
        difference = np.abs(with_users.render(odo, t_s=t_s).astype(np.int16)
                            - without.render(odo, t_s=t_s)).max(axis=2)
        changed = difference > 8
        inside = np.zeros_like(changed)
        for _uid, _kind, (x0, y0, x1, y1), _share in boxes:
            inside[max(0, int(y0) - 2):int(y1) + 3, max(0, int(x0) - 2):int(x1) + 3] = True
            assert (difference[int(y0):int(y1), int(x0):int(x1)] > 0).any()
        assert not (changed & ~inside).any(), k
        checked += len(boxes)
    assert checked > 0


def _street_with(parked: list[tuple[float, float]], heading_rad: float = 0.0):
    """A camera on the straight route and parked cars at (ahead m, left m) of it, with the
    car's heading relative to the ego's."""
    from drivelake.sim.scene import SceneCamera, SceneRenderer
    from drivelake.sim.traffic import Traffic

    camera = SceneCamera(640, 360, 1.3, 100.0)
    renderer = SceneRenderer(camera, np.random.default_rng(0), [])
    pose = renderer.pose(0.0)
    fx, fy = math.cos(pose[2]), math.sin(pose[2])
    cars = [(pose[0] + a * fx - left * fy, pose[1] + a * fy + left * fx, pose[2] + heading_rad,
             (200, 200, 205)) for a, left in parked]
    return camera, renderer, pose, Traffic(cars, [], [])


def test_a_building_front_hides_the_car_behind_it_column_by_column():
    """A front 5 m ahead across the left half of the view: a car 20 m ahead in the middle is
    drawn and boxed right of it only; one wholly behind it is neither drawn nor in the truth."""
    from drivelake.sim.traffic import draw_traffic, road_user_boxes

    camera, renderer, pose, traffic = _street_with([(20.0, 0.0), (25.0, 4.0)])
    wall = np.full(camera.width_px, np.inf)
    wall[: camera.width_px // 2] = 5.0
    boxes = road_user_boxes(camera, pose, traffic, renderer.path, 0.0, wall)
    assert [uid for uid, *_ in boxes] == ["parked-0"]
    (_uid, _kind, (x0, _y0, x1, _y1), share), = boxes
    whole = road_user_boxes(camera, pose, traffic, renderer.path, 0.0)
    wx0, _, wx1, _ = next(b for uid, _k, b, _s in whole if uid == "parked-0")
    assert wx0 < camera.width_px // 2 and x0 == camera.width_px // 2 and x1 == wx1
    assert share == pytest.approx((wx1 - x0) / (wx1 - wx0), abs=0.05)
    frame = np.zeros((camera.height_px, camera.width_px, 3), np.uint8)
    draw_traffic(frame, camera, pose, traffic, renderer.path, 0.0, wall)
    drawn = np.argwhere(frame.any(axis=2))
    assert len(drawn) > 100 and drawn[:, 1].min() >= camera.width_px // 2


def test_a_car_behind_a_nearer_one_shows_only_its_uncovered_share():
    from drivelake.sim.traffic import road_user_boxes

    camera, renderer, pose, traffic = _street_with([(12.0, 0.0), (18.0, 0.3)])
    share = {uid: s for uid, _k, _b, s in road_user_boxes(camera, pose, traffic,
                                                           renderer.path, 0.0)}
    assert share["parked-0"] == 1.0 and share["parked-1"] < 0.2


def test_a_car_seen_from_the_side_keeps_near_its_photographs_aspect():
    """Side-on, a car's parts span 3 times its height; the photograph (a rear view) is widened
    at most 1.3 times past its own aspect, and the truth box is the one drawn."""
    from drivelake.sim import car_sprites
    from drivelake.sim.traffic import MAX_STRETCH, road_user_boxes

    camera, renderer, pose, traffic = _street_with([(15.0, 0.0)], heading_rad=math.pi / 2)
    (_uid, _kind, (x0, y0, x1, y1), _share), = road_user_boxes(camera, pose, traffic,
                                                              renderer.path, 0.0)
    photo = car_sprites.coloured((200, 200, 205))
    assert (x1 - x0) / (y1 - y0) == pytest.approx(
        MAX_STRETCH * photo.shape[1] / photo.shape[0], rel=0.02)


def test_a_car_beside_the_camera_of_which_the_frame_holds_a_corner_shows_a_small_share():
    """A parked car 4 m ahead and 2.6 m to the right: its photograph reaches far past the
    frame's right edge and under the hood, so the frame holds only its upper-left part. The
    truth says how much of the car shows (the share a counting rule can use), and its box
    bounds what is drawn, inside the frame; the same car 15 m ahead shows whole."""
    from drivelake.evaluation.objects import COUNTABLE_SHARE
    from drivelake.sim.traffic import road_user_boxes

    for ahead_m, least, most in ((4.0, 0.05, COUNTABLE_SHARE), (15.0, 0.95, 1.0)):
        camera, renderer, pose, traffic = _street_with([(ahead_m, -2.6)])
        (_uid, _kind, (x0, y0, x1, y1), share), = road_user_boxes(camera, pose, traffic,
                                                                  renderer.path, 0.0)
        assert least <= share <= most, (ahead_m, share)
        assert 0 <= x0 < x1 <= camera.width_px and 0 <= y0 < y1 <= camera.hood_row_px


def test_at_night_cars_on_the_move_show_lit_lamps_and_parked_ones_stay_dark():
    """An oncoming car 25 m ahead shows two white headlamps and a car parked 20 m ahead none;
    the lamps lie on the oncoming car's drawn pixels, inside its truth box."""
    from drivelake.sim.traffic import (
        HEAD_LAMP_BGR,
        Oncoming,
        Traffic,
        draw_car_lamps,
        road_user_boxes,
    )

    camera, renderer, pose, parked = _street_with([(20.0, -2.6)])
    traffic = Traffic(parked.parked, [], [Oncoming(25.0, 0.0, 0.0, (40, 40, 40))])
    frame = np.zeros((camera.height_px, camera.width_px, 3), np.uint8)
    draw_car_lamps(frame, camera, pose, traffic, renderer.path, 0.0)
    lit = np.all(np.abs(frame.astype(int) - HEAD_LAMP_BGR) < 40, axis=2)
    boxes = {uid: box for uid, _k, box, _s in road_user_boxes(camera, pose, traffic,
                                                              renderer.path, 0.0)}
    assert set(boxes) == {"parked-0", "oncoming-0"}
    rows, cols = np.nonzero(lit)
    x0, y0, x1, y1 = boxes["oncoming-0"]
    assert rows.size > 4 and x0 <= cols.min() and cols.max() < x1 and y0 <= rows.min()
    assert rows.max() < y1
    middle = (x0 + x1) / 2  # one lamp either side of the car's middle
    assert (cols < middle).any() and (cols > middle).any()
    px0, _, px1, _ = boxes["parked-0"]
    assert not frame[:, int(px0):int(px1)].any()
