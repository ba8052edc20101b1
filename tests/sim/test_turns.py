"""The route's intersections and turns agree with their geometry and with the preset's mix."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from drivelake.sim.network import EGO_LATERAL_M, ROAD_HALF_WIDTH_M
from drivelake.sim.presets import PRESETS
from drivelake.sim.scene import SceneCamera
from drivelake.sim.truth import entry_exit, physical_bounds, turn_frames, turn_rows
from drivelake.sim.world import (
    BUMPER_AHEAD_M,
    REAR_BEHIND_M,
    Motion,
    crossing_frame,
    plan_intersections,
)


@pytest.fixture(scope="module")
def planned():
    return plan_intersections(np.random.default_rng(21), 60_000.0, "x", PRESETS["default"])


@pytest.fixture(scope="module", params=["default", "hard"])
def any_preset(request):
    return plan_intersections(np.random.default_rng(22), 30_000.0, "x", PRESETS[request.param])


def _heading_deg(path, s_m: float) -> float:
    return math.degrees(float(path.pose(s_m)[2][0]))


def test_heading_change_through_each_turn_matches_the_maneuver(any_preset):
    path, xs = any_preset
    for x in xs:
        before = _heading_deg(path, x.stop_line_m - 5.0)
        after = _heading_deg(path, (x.turn_end_m or x.centre_m) + 5.0)
        change = after - before
        if x.maneuver == "straight":
            assert abs(change) < 1e-6 and x.turn_start_m is None
        else:
            assert (change > 0) == (x.maneuver == "left"), x
            expected = 90.0 if x.kind in ("4way", "T") else None
            if expected:
                assert abs(abs(change) - expected) < 1e-6
            else:
                assert 28.0 <= abs(change) <= 40.0


def test_after_a_turn_the_ego_is_in_the_right_lane_of_the_exit_street(any_preset):
    path, xs = any_preset
    for x in (x for x in xs if x.turn_end_m is not None):
        px, py, h = (float(v[0]) for v in path.pose(x.turn_end_m + 3.0))
        nx, ny = x.node_xy
        # lateral of the ego to the right of the exit street's centre line through the node
        right_m = (px - nx) * math.sin(h) - (py - ny) * math.cos(h)
        assert abs(right_m - EGO_LATERAL_M) < 1e-6, x


def test_stop_lines_lie_before_the_node_and_before_the_turn_begins(any_preset):
    _, xs = any_preset
    for x in xs:
        assert x.stop_line_m < x.centre_m - 3.6
        if x.turn_start_m is not None:
            assert x.stop_line_m <= x.turn_start_m - 0.5


def test_the_mix_follows_the_preset_and_the_route_never_heads_back(planned):
    path, xs = planned
    share = Counter(x.maneuver for x in xs)
    n = len(xs)
    assert n > 250
    assert abs(share["left"] / n - 0.24) < 0.06
    assert abs(share["right"] / n - 0.28) < 0.06
    assert abs(share["straight"] / n - 0.48) < 0.06
    assert {x.kind for x in xs} == {"4way", "T", "Y"}
    assert all(x.maneuver != "straight" for x in xs if x.kind == "Y")
    headings = np.degrees(path.pose(np.arange(0.0, path.length_m, 5.0))[2]) - 90.0
    assert np.abs(headings).max() <= 90.0 + 1e-6
    bends = [p for p in path.pieces if p.curvature_per_m and 1 / abs(p.curvature_per_m) > 100]
    assert bends, "the default preset bends some legs gently"


def _drive_through(x, speed_mps=8.0, fps=10.0, path=None) -> Motion:
    n = int((x.centre_m + 80.0) / speed_mps * fps)
    t = np.arange(n) / fps
    return Motion(fps, t, speed_mps * t, np.full(n, speed_mps), np.zeros(n), [x], path)


def test_truth_bounds_of_a_turn_without_signage_are_the_arc_and_with_a_stop_sign_end_there(planned):
    path, xs = planned
    camera = SceneCamera(960, 540)
    turn = next(x for x in xs if x.maneuver == "right" and x.kind == "4way" and x.centre_m > 100)
    none = replace(turn, control="none")
    motion = _drive_through(none, path=path)
    start, end = turn_frames(motion, none)
    assert entry_exit(motion, none, camera) == (start, end)
    assert motion.odometer_m[start] >= turn.turn_start_m > motion.odometer_m[start - 1]
    sign = replace(turn, control="stop_sign")
    entry, exit_frame = entry_exit(_drive_through(sign, path=path), sign, camera)
    assert entry is not None and entry < end and exit_frame == end
    rows = turn_rows(motion, {"drive_id": "d"})
    mine = [r for r in rows if r["mark_id"] == turn.mark_id]
    assert len(mine) == 1 and mine[0]["direction"] == "right"
    assert mine[0]["heading_change_deg"] == pytest.approx(-90.0)


def test_straight_through_an_uncontrolled_intersection_has_no_bounds(planned):
    path, xs = planned
    x = next(x for x in xs if x.maneuver == "straight" and x.centre_m > 100)
    none = replace(x, control="none")
    assert entry_exit(_drive_through(none, path=path), none, SceneCamera(960, 540)) == (None, None)


def test_hard_turns_some_piecemeal_with_a_creep_between_two_half_arcs():
    path, xs = plan_intersections(np.random.default_rng(5), 20_000.0, "x", PRESETS["hard"])
    piecemeal = [x for x in xs if x.pause_m]
    assert piecemeal and len(piecemeal) < len([x for x in xs if x.turn_deg])
    for x in piecemeal:
        a, b = x.pause_m
        mid = _heading_deg(path, (a + b) / 2) - _heading_deg(path, x.stop_line_m - 1.0)
        assert abs(abs(mid) - 45.0) < 1e-6 and 3.0 <= b - a <= 6.0


def test_physical_bounds_going_straight_run_from_the_line_to_the_rear_bumper_past_the_far_curb(
        planned):
    path, xs = planned
    x = next(x for x in xs if x.maneuver == "straight" and x.kind == "4way" and x.centre_m > 100)
    painted = replace(x, stop_line_contrast=1.0, control="none")
    motion = _drive_through(painted, path=path)
    entry, exit_frame = physical_bounds(motion, painted)
    odo = motion.odometer_m
    assert entry == crossing_frame(motion, x.stop_line_m)
    far_curb_m = x.centre_m + ROAD_HALF_WIDTH_M
    assert odo[exit_frame] - REAR_BEHIND_M >= far_curb_m > odo[exit_frame - 1] - REAR_BEHIND_M
    # no line painted: the front bumper over the crossing road's near curb instead
    bare = replace(painted, stop_line_contrast=0.0)
    entry, _ = physical_bounds(motion, bare)
    near_curb_m = x.centre_m - ROAD_HALF_WIDTH_M
    assert odo[entry] + BUMPER_AHEAD_M >= near_curb_m > odo[entry - 1] + BUMPER_AHEAD_M


def test_physical_exit_of_a_turn_is_the_rear_bumper_past_the_arc_and_differs_from_the_criteria(
        planned):
    path, xs = planned
    turn = next(x for x in xs if x.maneuver == "left" and x.kind == "4way" and x.centre_m > 100)
    sign = replace(turn, control="stop_sign", stop_line_contrast=1.0)
    motion = _drive_through(sign, path=path)
    entry, exit_frame = physical_bounds(motion, sign)
    assert motion.odometer_m[exit_frame] >= turn.turn_end_m + REAR_BEHIND_M
    assert motion.odometer_m[exit_frame - 1] < turn.turn_end_m + REAR_BEHIND_M
    criteria = entry_exit(motion, sign, SceneCamera(960, 540))
    assert criteria[1] < exit_frame  # the criteria end the visit at the arc's end
    assert criteria[0] != entry  # a stop sign's entry is where it leaves the view


def test_physical_bounds_exist_going_straight_through_an_uncontrolled_intersection(planned):
    path, xs = planned
    x = next(x for x in xs if x.maneuver == "straight" and x.centre_m > 100)
    none = replace(x, control="none")
    entry, exit_frame = physical_bounds(_drive_through(none, path=path), none)
    assert entry is not None and exit_frame > entry
