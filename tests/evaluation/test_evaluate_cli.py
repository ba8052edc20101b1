"""`drivelake evaluate` end to end on a small hand-built lake, and its bad-input errors."""

from __future__ import annotations

import json

import pytest

from drivelake.cli import main
from tests.sql.test_bounds import STOP_SIGN
from tests.sql.test_evidence import _lake, _ran, _write
from tests.sql.test_visits import DRIVE

HEADER = "drive_id,mark_id,signage,maneuver,entry_frame,exit_frame\n"


@pytest.fixture
def lake(tmp_path):
    """Drive at 10 m/s, 10 Hz; a stop sign leaves the view at frame 125 -> bounds 125..155."""
    lake = _lake(tmp_path / "lake")
    _ran(lake, "objects", "motion")
    _write(lake, "objects", [dict(r, det_no=n) for n, r in enumerate(STOP_SIGN)])
    return lake


def test_measures_and_files_against_a_truth_csv(lake, tmp_path, capsys):
    truth = tmp_path / "truth.csv"
    truth.write_text(HEADER + f"{DRIVE},A,stop_sign,straight,120,150\n"
                              f"{DRIVE},Z,traffic_light,left,10,20\n")  # Z: no such visit
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--lake", str(lake.root), "--truth", str(truth), "--json", str(out),
                 "--plots", str(tmp_path / "plots")]) == 0
    report = json.loads(out.read_text())
    assert (report["n_truth"], report["n_matched"]) == (2, 1)
    assert report["missed_truth"] == [f"{DRIVE}/Z"]
    # the missed visit Z is wrong in both accuracies and has its own column
    assert report["signage_accuracy"] == 0.5 and report["maneuver_accuracy"] == 0.5
    assert report["signage_confusion"]["traffic_light"] == {"missed": 1}
    assert report["missed"] == 1
    assert report["entry_time_error_s"]["median"] == pytest.approx(0.5)
    assert report["entry_distance_error_m"]["median"] == pytest.approx(5.0)
    assert report["overlap_dice"]["median"] == pytest.approx(2.5 / 3.0)
    assert report["failures"] == {"no visit (missed)": 1}
    assert set(report["by_signage"]) == {"stop_sign", "traffic_light"}
    assert report["by_signage"]["traffic_light"]["n_matched"] == 0
    for key in ("q25", "q75", "rmse", "within_1s"):
        assert key in report["entry_time_error_s"]
    for name in ("figure10.png", "table1.md", "table1.png"):
        assert (tmp_path / "plots" / name).stat().st_size > 0
    assert "| all | 2 |" in capsys.readouterr().out


def test_a_truth_odometer_is_compared_with_the_lakes_apart_from_the_entry_error(lake, tmp_path):
    # the lab's own odometer says 122 m at frame 120 where the lake's says 120 m (10 m/s, 10 Hz)
    truth = tmp_path / "truth.csv"
    truth.write_text("drive_id,mark_id,signage,maneuver,entry_frame,exit_frame,entry_dist_m\n"
                     f"{DRIVE},A,stop_sign,straight,120,150,122.0\n")
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--lake", str(lake.root), "--truth", str(truth),
                 "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["entry_distance_error_m"]["median"] == pytest.approx(5.0)  # both on the lake's
    assert report["odometer_error_at_entry_m"]["median"] == pytest.approx(2.0)


@pytest.mark.parametrize("content, problem", [
    ("drive_id,mark_id\nD,A\n", "missing column(s) signage, maneuver, entry_frame, exit_frame"),
    (HEADER + "D,A,yield,straight,1,2\n", "signage ['yield'] not one of"),
    (HEADER + "D,A,none,straight,one,2\n", "entry_frame must be whole frame numbers"),
    (HEADER, "no truth rows"),
])
def test_a_broken_truth_file_is_named_with_its_problem(lake, tmp_path, capsys, content, problem):
    truth = tmp_path / "bad.csv"
    truth.write_text(content)
    assert main(["evaluate", "--lake", str(lake.root), "--truth", str(truth)]) == 1
    err = capsys.readouterr().err
    assert "bad.csv" in err and problem in err


def test_a_truth_folder_without_visits_is_refused(lake, tmp_path, capsys):
    assert main(["evaluate", "--lake", str(lake.root), "--truth", str(tmp_path)]) == 1
    assert "no visits.parquet or visits.csv" in capsys.readouterr().err


def test_physical_bounds_and_lighting_are_reported_beside_the_criteria(lake, tmp_path):
    folder = tmp_path / "truth"
    folder.mkdir()
    (folder / "visits.csv").write_text(
        "drive_id,mark_id,signage,maneuver,entry_frame,exit_frame,physical_entry_frame,"
        f"physical_exit_frame,lighting\n{DRIVE},A,stop_sign,straight,120,150,125,140,night\n")
    (folder / "scans.csv").write_text(
        "drive_id,direction,start_frame,peak_frame,end_frame,peak_yaw_deg\n"
        f"{DRIVE},left,100,110,120,45.0\n")
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--lake", str(lake.root), "--truth", str(folder),
                 "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    # estimated bounds 125..155: criteria entry 0.5 s early, physical entry exact
    assert report["entry_time_error_s"]["median"] == pytest.approx(0.5)
    assert report["physical"]["entry_time_error_s"]["median"] == pytest.approx(0.0)
    assert report["physical"]["overlap_dice"]["median"] == pytest.approx(2 * 15 / (15 + 30))
    assert report["by_lighting"]["night"]["n_truth"] == 1
    assert report["spurious_bounds"]["on_extra_visits"] == 0 and report["missed"] == 0
    # this lake has no cabin video: the truth scan cannot be looked at, and says so
    assert report["scans"]["n_truth_without_cabin_frames"] == 1
    assert report["scans"]["processed"]["n_truth"] == 0
