"""Turn detection measures on hand-made truth arcs and detections."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from drivelake.evaluation.truth import TruthError, load_turns
from drivelake.evaluation.turns import turn_measures

TRUTH = [
    {"drive_id": "d", "kind": "turn", "direction": "left", "start_frame": 100, "end_frame": 200},
    {"drive_id": "d", "kind": "turn", "direction": "right", "start_frame": 400, "end_frame": 480},
    {"drive_id": "d", "kind": "bend", "direction": "left", "start_frame": 600, "end_frame": 900},
    {"drive_id": "d", "kind": "turn", "direction": "left", "start_frame": 1200, "end_frame": 1290},
]


def _det(peak, start, end, direction, height=1.0):
    return {"drive_id": "d", "direction": direction, "start_frame": start, "peak_frame": peak,
            "end_frame": end, "peak_height": height}


def test_turn_measures_count_direction_timing_bends_and_straights():
    detected = [
        _det(150, 110, 215, "left"),            # turn 1: right way, start 10 f, end 15 f off
        _det(150, 100, 200, "right", 0.3),      # a weaker second peak on turn 1: ignored
        _det(440, 430, 470, "left"),            # turn 2: wrong direction, 30 / 10 f off
        _det(750, 700, 800, "left"),            # on the bend: a false turn there
        _det(1000, 980, 1020, "right"),         # on a straight road
    ]                                           # turn 3: missed
    got = turn_measures(TRUTH, detected, {"d": 10.0})
    assert got["n_turns"] == 3 and got["n_detected"] == 2
    assert got["direction_accuracy"] == pytest.approx(1 / 3)
    assert got["start_error_s_median"] == pytest.approx(2.0)  # (1 s, 3 s)
    assert got["end_error_s_median"] == pytest.approx(1.25)  # (1.5 s, 1 s)
    assert got["n_bends"] == 1 and got["bends_without_turn"] == 0.0
    assert got["turns_on_straights"] == 1


def test_a_peak_just_outside_an_arc_belongs_to_it_within_the_margin():
    got = turn_measures(TRUTH[:1], [_det(205, 120, 210, "left")], {"d": 10.0}, margin_s=1.0)
    assert got["n_detected"] == 1 and got["turns_on_straights"] == 0
    got = turn_measures(TRUTH[:1], [_det(215, 120, 220, "left")], {"d": 10.0}, margin_s=1.0)
    assert got["n_detected"] == 0 and got["turns_on_straights"] == 1


def test_turn_truth_beside_the_visits_is_read_and_checked(tmp_path):
    pq.write_table(pa.table({"drive_id": ["d"], "mark_id": ["m"]}), tmp_path / "visits.parquet")
    assert load_turns(tmp_path) is None
    pq.write_table(pa.Table.from_pylist(TRUTH), tmp_path / "turns.parquet")
    assert load_turns(tmp_path).num_rows == 4
    pq.write_table(pa.Table.from_pylist([{**TRUTH[0], "kind": "loop"}]), tmp_path / "turns.parquet")
    with pytest.raises(TruthError, match="turns.parquet: unknown kind value"):
        load_turns(tmp_path)
