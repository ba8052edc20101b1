"""Head pose per yaw bin and head scans per zone, on hand-made truth with exact answers."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.evaluation.headpose import headpose_measures
from drivelake.evaluation.scans import Scan, Zones, match_scans, scan_measures


def test_yaw_error_per_15_degree_bin_and_the_share_with_a_pose():
    true = np.array([0.0, 5.0, 10.0, 100.0, 100.0, -130.0, 135.0, 150.0])
    est = np.array([2.0, 3.0, np.nan, 80.0, 70.0, -120.0, 130.0, 150.0])
    m = headpose_measures(true, est, n_not_processed=3)
    bins = m["by_yaw_bin"]
    assert bins["+0..+15"]["n_frames"] == 3
    assert bins["+0..+15"]["with_pose"] == pytest.approx(2 / 3)
    assert bins["+0..+15"]["mae_deg"] == pytest.approx(2.0)  # |2-0|, |3-5|
    assert bins["+90..+105"]["mae_deg"] == pytest.approx(25.0)
    assert bins["+90..+105"]["bias_deg"] == pytest.approx(-25.0)
    assert bins["-135..-120"]["mae_deg"] == pytest.approx(10.0)
    assert bins["+120..+135"]["n_frames"] == 1  # 135 itself belongs to the last bin
    assert m["n_beyond_range"] == 1 and m["n_not_processed"] == 3
    assert m["all"]["n_frames"] == 8 and m["all"]["with_pose"] == pytest.approx(7 / 8)


def _s(peak, direction="left", yaw=40.0, drive="D1", half=0.5):
    return Scan(drive, direction, peak - half, peak, peak + half, yaw)


def test_scans_match_one_to_one_on_side_and_overlap():
    truth = [_s(10.0), _s(20.0, "right", -50.0), _s(30.0)]
    est = [_s(10.2, yaw=35.0), _s(10.4, yaw=45.0), _s(20.1, "left"), _s(30.0, drive="D2")]
    assert match_scans(truth, est) == {0: 0}  # right side differs; other drive


def test_scan_recall_precision_and_peak_error_per_zone():
    # one truth visit: approach from t=90 s, entry at 100 s, exit at 108 s, +-5 s window
    zones = [Zones("D1", 90.0, 100.0, 108.0, 5.0)]
    truth = [_s(92.0), _s(101.0, "right", -60.0), _s(106.0), _s(300.0)]
    est = [_s(92.1, yaw=50.0), _s(101.2, "right", -55.0), _s(104.0, "right", -30.0)]
    looked = {"D1": [(80.0, 120.0)]}  # the scan at 300 s was never looked at
    m = scan_measures(truth, est, zones, looked)
    assert m["n_truth_not_processed"] == 1
    assert m["processed"]["recall"] == pytest.approx(2 / 3)
    assert m["processed"]["precision"] == pytest.approx(2 / 3)
    assert (m["approach"]["n_truth"], m["approach"]["recall"]) == (1, 1.0)
    assert m["approach"]["peak_error_deg_mean"] == pytest.approx(10.0)
    assert (m["inside"]["n_truth"], m["inside"]["n_estimated"]) == (2, 2)
    assert m["inside"]["recall"] == pytest.approx(0.5) and m["inside"]["precision"] == 0.5
    assert m["inside"]["peak_error_deg_mean"] == pytest.approx(-5.0)
    assert m["near_entry"]["n_truth"] == 1  # 92 and 106 lie beyond +-5 s of 100
