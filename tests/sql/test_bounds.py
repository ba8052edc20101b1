"""`bounds`: the paper's entry/exit rules [4.5], one small table set per branch of the matrix."""

from __future__ import annotations

import pytest

from drivelake.warehouse import connect
from tests.sql.test_evidence import DRIVE, _detections, _lake, _ran, _write

STOP_SIGN = _detections("stop sign", range(100, 125), 1500, 400, 1560, 460)  # leaves view at 125
LIGHT = _detections("traffic light", range(100, 130), 900, 100, 930, 170)  # passed at 130
LEFT_TURN = [{"turn_no": 1, "direction": "left", "start_frame": 140, "peak_frame": 155,
              "end_frame": 170}]
RIGHT_TURN = [dict(LEFT_TURN[0], direction="right")]
LINE = [{"crossing_no": 1, "crossing_frame": 140, "crossing_dist_m": 140.0}]


def _bounds(tmp_path, objects=(), turns=(), crossings=(), halt=None):
    speed = (lambda k: 0.0 if halt[0] <= k <= halt[1] else 8.0) if halt else (lambda k: 8.0)
    lake = _lake(tmp_path, speed=speed)
    _ran(lake, "objects", "motion", "stoplines")
    rows = [dict(r, det_no=n) for n, r in enumerate(objects)]
    if rows:
        _write(lake, "objects", rows)
    if turns:
        _write(lake, "turns", list(turns))
    if crossings:
        _write(lake, "stopline_crossings", list(crossings))
    return connect(lake).execute("""SELECT signage, maneuver, entry_frame, entry_rule, exit_frame,
                                           exit_rule, reason FROM bounds""").fetchone()


@pytest.mark.parametrize("objects, turns, crossings, halt, expected", [
    (STOP_SIGN, (), (), None,
     ("stop_sign", "straight", 125, "stop_sign_out_of_view", 155, "entry_plus_30m", None)),
    (STOP_SIGN, LEFT_TURN, (), None,
     ("stop_sign", "left", 125, "stop_sign_out_of_view", 170, "turn_end", None)),
    (LIGHT, (), LINE, None,
     ("traffic_light", "straight", 140, "stop_line_crossing", 145, "single_array_plus_15m", None)),
    (LIGHT, (), LINE, (141, 152),  # halted just past the line: entry when it moves again
     ("traffic_light", "straight", 153, "movement_after_halt", 145, "single_array_plus_15m",
      "exit before entry")),
    (LIGHT, (), (), None,
     ("traffic_light", "straight", 115, "single_array_minus_15m", 145, "single_array_plus_15m",
      None)),
    (LIGHT, LEFT_TURN, (), None,
     ("traffic_light", "left", 115, "single_array_minus_15m", 170, "turn_end", None)),
    ((), LEFT_TURN, (), None, ("none", "left", 140, "turn_start", 170, "turn_end", None)),
    ((), (), (), None, ("none", "straight", None, None, None, None, "none_straight")),
    # the rest of the matrix: right turns, halts and stop lines with turns
    (STOP_SIGN, RIGHT_TURN, (), (110, 118),  # halted at the sign: entry is still its leaving
     ("stop_sign", "right", 125, "stop_sign_out_of_view", 170, "turn_end", None)),
    (STOP_SIGN, (), LINE, (110, 118),  # a stop line does not move a stop sign's entry
     ("stop_sign", "straight", 125, "stop_sign_out_of_view", 155, "entry_plus_30m", None)),
    (LIGHT, RIGHT_TURN, LINE, None,
     ("traffic_light", "right", 140, "stop_line_crossing", 170, "turn_end", None)),
    (LIGHT, LEFT_TURN, LINE, (141, 152),
     ("traffic_light", "left", 153, "movement_after_halt", 170, "turn_end", None)),
    (LIGHT, (), (), (110, 118),  # halted with no line: the array rule still decides
     ("traffic_light", "straight", 115, "single_array_minus_15m", 145, "single_array_plus_15m",
      None)),
    ((), RIGHT_TURN, (), (120, 130),  # halted at an uncontrolled corner, then turned
     ("none", "right", 140, "turn_start", 170, "turn_end", None)),
    ((), (), LINE, None, ("none", "straight", None, None, None, None, "none_straight")),
])
def test_rule_matrix(tmp_path, objects, turns, crossings, halt, expected):
    assert _bounds(tmp_path, objects, turns, crossings, halt) == expected


def test_a_visit_whose_processors_have_not_run_has_a_reason_not_an_error(tmp_path):
    lake = _lake(tmp_path)
    row = connect(lake).execute("SELECT entry_frame, reason FROM bounds").fetchone()
    assert row == (None, "objects not run")


def test_at_a_light_bounds_wait_for_the_stop_line_processor(tmp_path):
    from drivelake.warehouse import RunLog

    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(LIGHT)])
    query = "SELECT signage, entry_frame, exit_frame, reason FROM bounds"
    assert connect(lake).execute(query).fetchone() == ("traffic_light", None, None,
                                                       "stoplines not run")
    RunLog(lake).add(step="stoplines", status="failed", participant_id="P01", drive_id=DRIVE)
    assert connect(lake).execute(query).fetchone()[3] == "stoplines failed"
    _ran(lake, "stoplines")  # ran and found no line: the array rule decides
    assert connect(lake).execute(query).fetchone() == ("traffic_light", 115, 145, None)


def test_entry_distance_parameter_changes_the_result_without_sql_edits(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(LIGHT)])
    region = tmp_path / "region.toml"
    region.write_text("light_single_entry_before_m = 25\n")
    row = connect(lake, params=region).execute("SELECT entry_frame FROM bounds").fetchone()
    assert row == (105,)


def _growing(frames, x0, y_bottom, h0, h1, width_share=0.4):
    """A light box whose height grows linearly from h0 to h1 px over `frames`."""
    frames = list(frames)
    rows = []
    for i, k in enumerate(frames):
        h = h0 + (h1 - h0) * i / max(1, len(frames) - 1)
        rows.append({"frame": k, "det_no": 0, "class": "traffic light", "score": 0.8,
                     "x0_px": x0, "y0_px": y_bottom - h, "x1_px": x0 + h * width_share,
                     "y1_px": y_bottom})
    return rows


def test_two_light_arrays_enter_at_the_density_minimum_and_exit_past_the_last(tmp_path):
    near = _growing(range(100, 130), 900, 300, 20, 80)  # passed at 130
    far = [dict(r, det_no=1) for r in _growing(range(118, 166), 960, 250, 8, 80)]  # passed at 166
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines")
    _write(lake, "objects", near + far)
    con = connect(lake)
    arrays = con.execute("SELECT n_arrays, first_peak_frame, second_peak_frame, near_pass_frame "
                         "FROM int_light_arrays").fetchone()
    assert arrays[0] == 2 and arrays[1] < 130 < arrays[2]
    assert 129 <= arrays[3] <= 136
    row = con.execute("SELECT entry_frame, entry_rule, exit_frame, exit_rule, reason FROM bounds"
                      ).fetchone()
    assert row == (arrays[3], "multi_array_density_minimum", 169, "last_array_plus_2_5m", None)


def test_one_array_has_one_density_peak(tmp_path):
    lake = _lake(tmp_path)
    _ran(lake, "objects", "motion", "stoplines")
    _write(lake, "objects", _growing(range(100, 130), 900, 300, 20, 80))
    con = connect(lake)
    assert con.execute("SELECT n_arrays FROM int_light_arrays").fetchone() == (1,)
    assert con.execute("SELECT entry_rule, exit_rule FROM bounds").fetchone() == \
        ("single_array_minus_15m", "single_array_plus_15m")


def _two_arrays():
    near = _growing(range(100, 130), 900, 300, 20, 80)  # passed at 130
    far = [dict(r, det_no=1) for r in _growing(range(118, 166), 960, 250, 8, 80)]  # passed at 166
    return near + far


@pytest.mark.parametrize("turns, crossings, halt, expected", [
    ((), LINE, None, (140, "stop_line_crossing", 169, "last_array_plus_2_5m")),
    (LEFT_TURN, LINE, None, (140, "stop_line_crossing", 170, "turn_end")),
    (RIGHT_TURN, LINE, (141, 152), (153, "movement_after_halt", 170, "turn_end")),
])
def test_several_arrays_with_a_line_or_a_turn(tmp_path, turns, crossings, halt, expected):
    speed = (lambda k: 0.0 if halt[0] <= k <= halt[1] else 8.0) if halt else (lambda k: 8.0)
    lake = _lake(tmp_path, speed=speed)
    _ran(lake, "objects", "motion", "stoplines")
    _write(lake, "objects", _two_arrays())
    if turns:
        _write(lake, "turns", list(turns))
    _write(lake, "stopline_crossings", list(crossings))
    row = connect(lake).execute("SELECT entry_frame, entry_rule, exit_frame, exit_rule FROM bounds"
                                ).fetchone()
    assert row == expected
