"""Evaluation measures on hand-made truth/estimate pairs with exact answers."""

from __future__ import annotations

import pytest

from drivelake.evaluation.measures import (
    Visit,
    attach_scan_counts,
    dice,
    error_summary,
    match,
    measures,
    spurious_bounds,
)


def _v(mark, entry_s, exit_s, signage="stop_sign", maneuver="straight", entry_m=None,
       exit_m=None, window=None, frame=None, reason=None, drive="D1", visit_id=None):
    return Visit(drive, mark, signage, maneuver, entry_s, exit_s, entry_m, exit_m, reason,
                 visit_id, window, frame)


def test_dice_of_intervals():
    assert dice((0, 10), (0, 10)) == 1.0
    assert dice((0, 10), (5, 15)) == pytest.approx(0.5)
    assert dice((0, 10), (20, 30)) == 0.0
    assert dice((0, 4), (1, 3)) == pytest.approx(2 * 2 / 6)
    assert dice((3, 3), (3, 3)) == 0.0


def test_error_summary_uses_absolute_quartiles_and_signed_rmse():
    s = error_summary([-2.0, 1.0, 0.5, 6.0], 1.0, "within_1s")
    assert s["median"] == pytest.approx(1.5)
    assert s["q25"] == pytest.approx(0.875)
    assert s["q75"] == pytest.approx(3.0)
    assert s["rmse"] == pytest.approx((41.25 / 4) ** 0.5)
    assert s["within_1s"] == pytest.approx(0.5)
    assert s["n_over_5"] == 1


def test_each_truth_row_matches_one_visit_and_the_pass_holding_its_entry():
    truth = [_v("A", 100.0, 110.0, frame=300), _v("A", 400.0, 410.0, frame=1200),
             _v("B", 200.0, 210.0, frame=600)]
    first = _v("A", 101.0, 111.0, window=(100, 500), visit_id="A1")
    second = _v("A", 401.0, 409.0, window=(1000, 1400), visit_id="A2")
    other = _v("C", 1.0, 2.0, window=(0, 50), visit_id="C1")
    result = match(truth, [second, first, other])
    got = {(p.truth.entry_frame, p.estimate.visit_id if p.estimate else None)
           for p in result.pairs}
    assert got == {(300, "A1"), (1200, "A2"), (600, None)}
    assert [e.visit_id for e in result.extra] == ["C1"]


def test_measures_of_a_small_study():
    truth = [
        _v("A", 100.0, 110.0, "stop_sign", "left", 50.0, 80.0, frame=1),
        _v("B", 200.0, 210.0, "traffic_light", "straight", 500.0, 530.0, frame=2),
        _v("C", 300.0, 306.0, "traffic_light", "right", 900.0, 920.0, frame=3),
        _v("D", 400.0, 410.0, "none", "straight", frame=4),  # missed: no visit at all
    ]
    est = [
        _v("A", 100.5, 110.0, "stop_sign", "left", 52.0, 80.0, window=(0, 9)),
        _v("B", 203.0, 213.0, "traffic_light", "straight", 530.0, 560.0, window=(0, 9)),
        _v("C", None, None, "stop_sign", "straight", window=(0, 9), reason="no entry evidence"),
    ]
    pairs = match(truth, est).pairs
    m = measures(pairs)
    assert (m["n_truth"], m["n_matched"], m["n_with_bounds"]) == (4, 3, 2)
    # over all 4 truth visits: D, missed, is wrong in both and sits in the `missed` column
    assert m["signage_accuracy"] == pytest.approx(2 / 4)
    assert m["signage_confusion"]["traffic_light"] == {"stop_sign": 1, "traffic_light": 1}
    assert m["signage_confusion"]["none"] == {"missed": 1}
    assert m["maneuver_accuracy"] == pytest.approx(2 / 4)
    assert m["missed"] == 1
    assert m["entry_time_error_s"]["median"] == pytest.approx(1.75)
    assert m["entry_time_error_s"]["within_1s"] == pytest.approx(0.5)
    assert m["entry_distance_error_m"]["median"] == pytest.approx(16.0)
    assert m["entry_distance_error_m"]["within_10m"] == pytest.approx(0.5)
    # A: [100,110] vs [100.5,110] -> 19/19.5; B: [200,210] vs [203,213] -> 0.7
    assert m["overlap_dice"]["median"] == pytest.approx((19 / 19.5 + 0.7) / 2)
    assert m["overlap_dice"]["above_0_75"] == pytest.approx(0.5)
    assert m["failures"] == {"no entry evidence": 1, "no visit (missed)": 1}


def test_scan_counts_inside_truth_and_estimated_bounds_and_around_entry():
    truth = [_v("A", 100.0, 110.0, frame=1)]
    est = [_v("A", 104.0, 112.0, window=(0, 9))]
    pairs = match(truth, est).pairs
    attach_scan_counts(pairs, {"D1": [98.0, 101.0, 105.0, 111.0, 120.0]}, window_s=5.0)
    p = pairs[0]
    assert (p.scans_truth_bounds, p.scans_est_bounds) == (2, 2)
    assert (p.scans_truth_window, p.scans_est_window) == (3, 2)  # [95, 105] vs [99, 109]
    m = measures(pairs)
    assert m["scan_count_diff_bounds"] == {"n": 1, "n_diff": 0, "frac_diff": 0.0,
                                          "mean_abs_diff": 0.0}
    assert m["scan_count_diff_window"]["n_diff"] == 1
    attach_scan_counts(pairs, {"D1": [98.0, 101.0, 111.5]}, window_s=2.0)
    assert (pairs[0].scans_truth_bounds, pairs[0].scans_est_bounds) == (1, 1)
    assert (pairs[0].scans_truth_window, pairs[0].scans_est_window) == (2, 0)
    assert measures(pairs)["scan_count_diff_window"]["n_diff"] == 1


def test_a_missed_visit_lowers_accuracy():
    truth = [_v("A", 100.0, 110.0, frame=1), _v("B", 200.0, 210.0, frame=2)]
    found_both = measures(match(truth, [_v("A", 100.0, 110.0, window=(0, 9)),
                                        _v("B", 200.0, 210.0, window=(0, 9))]).pairs)
    found_one = measures(match(truth, [_v("A", 100.0, 110.0, window=(0, 9))]).pairs)
    assert found_both["signage_accuracy"] == 1.0
    assert found_one["signage_accuracy"] == 0.5 and found_one["maneuver_accuracy"] == 0.5
    assert found_one["signage_confusion"]["stop_sign"] == {"missed": 1, "stop_sign": 1}


def test_spurious_bounds_where_the_truth_has_none_are_counted():
    truth = [_v("A", None, None, "none", "straight", frame=1),
             _v("B", None, None, "none", "straight", frame=2)]
    est = [_v("A", 50.0, 60.0, "none", "straight", window=(0, 9)),
           _v("B", None, None, "none", "straight", window=(0, 9)),
           _v("X", 10.0, 20.0, window=(0, 9), visit_id="X1")]
    matching = match(truth, est)
    assert measures(matching.pairs)["spurious_bounds"]["on_truth_without_bounds"] == 1
    assert spurious_bounds(matching.pairs, matching.extra) == {
        "n_truth_without_bounds": 2, "on_truth_without_bounds": 1, "on_extra_visits": 1}


def test_an_extra_visit_on_a_drive_without_truth_is_counted():
    truth = [_v("A", 100.0, 110.0, frame=1, drive="D1")]
    est = [_v("A", 100.0, 110.0, window=(0, 9), drive="D1", visit_id="A1"),
           _v("A", 5.0, 9.0, window=(0, 9), drive="D2", visit_id="D2A"),
           _v("Q", None, None, window=None, drive="D2", visit_id="gone")]  # no window: no pass
    assert [e.visit_id for e in match(truth, est).extra] == ["D2A"]
