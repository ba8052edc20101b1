"""Stop-line crossing measures on hand-made truth lines and detections."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from drivelake.evaluation.stoplines import stopline_measures
from drivelake.evaluation.truth import TruthError, load_stoplines

TRUTH = [
    {"drive_id": "d", "crossing_frame": 100, "contrast": 1.0},
    {"drive_id": "d", "crossing_frame": 400, "contrast": 0.7},
    {"drive_id": "d", "crossing_frame": 700, "contrast": 0.35},   # faint
    {"drive_id": "d", "crossing_frame": 1000, "contrast": None},  # no contrast given: visible
    {"drive_id": "e", "crossing_frame": 100, "contrast": 1.0},
    {"drive_id": "e", "crossing_frame": 900, "contrast": 0.0},    # no line painted: not a line
]


def _det(drive_id, frame):
    return {"drive_id": drive_id, "crossing_frame": frame}


def test_visible_lines_within_tolerance_faint_ones_apart_and_false_crossings():
    detected = [
        _det("d", 102),   # line 1, 2 frames late
        _det("d", 392),   # line 2, 8 frames early: found, outside +-3
        _det("d", 520),   # nothing within 2 s (20 frames at 10 fps): false (a zebra, say)
        _det("d", 703),   # the faint line, found
        _det("e", 97),    # drive e's line, 3 frames early
        _det("e", 104),   # a second crossing on that line: false
    ]                     # line 4 (frame 1000) missed
    got = stopline_measures(TRUTH, detected, {"d": 10.0, "e": 10.0})
    assert got["n_visible"] == 4
    assert got["within_tolerance"] == pytest.approx(2 / 4)
    assert got["errors_frames"] == [-8, -3, 2]
    assert got["error_frames_median"] == -3
    assert (got["n_faint"], got["faint_found"]) == (1, 1)
    assert (got["n_detected"], got["false_crossings"]) == (6, 2)
    assert got["false_share"] == pytest.approx(2 / 6)


def test_lines_outside_the_processed_windows_are_counted_apart():
    got = stopline_measures(TRUTH, [_det("d", 102)], {"d": 10.0, "e": 10.0},
                            processed={"d": [(0, 500)]})
    assert got["n_visible"] == 2 and got["within_tolerance"] == 0.5  # lines at 100 and 400
    assert got["n_not_processed"] == 3  # d's lines at 700 and 1000, all of drive e's


def test_each_detection_goes_to_the_nearest_line_once():
    lines = [{"drive_id": "d", "crossing_frame": 100}, {"drive_id": "d", "crossing_frame": 110}]
    got = stopline_measures(lines, [_det("d", 108), _det("d", 101)], {"d": 30.0})
    assert got["errors_frames"] == [-2, 1] and got["false_crossings"] == 0


def test_stopline_truth_beside_the_visits_is_read_and_checked(tmp_path):
    pq.write_table(pa.table({"drive_id": ["d"], "mark_id": ["m"]}), tmp_path / "visits.parquet")
    assert load_stoplines(tmp_path) is None
    pacsv.write_csv(pa.table({"drive_id": ["d"], "crossing_frame": [5]}),
                    tmp_path / "stoplines.csv")
    assert load_stoplines(tmp_path).num_rows == 1
    pacsv.write_csv(pa.table({"drive_id": ["d"]}), tmp_path / "stoplines.csv")
    with pytest.raises(TruthError, match="stoplines.csv: missing column"):
        load_stoplines(tmp_path)
