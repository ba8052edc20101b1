"""Drive logs: CSV/GPX parsing, junk lines reported, repairs flagged not dropped."""

import pytest

from ingest.drivelog import DriveLogError, read_drive_log

HEADER = "ts_utc,lat,lon\n"


def _write(tmp_path, body, name="drive_log.csv"):
    path = tmp_path / name
    path.write_text(body)
    return path


def test_csv_with_iso_and_epoch_times(tmp_path):
    log = read_drive_log(_write(tmp_path, HEADER + "2026-05-04T12:00:00Z,42.0,-71.0\n"
                                          "1777896002,42.0001,-71.0\n"))
    assert [w.ts_utc.isoformat() for w in log.waypoints] == [
        "2026-05-04T12:00:00+00:00", "2026-05-04T12:00:02+00:00"]


def test_junk_lines_are_counted_with_their_line_numbers(tmp_path):
    body = HEADER + "2026-05-04T12:00:00Z,42.0,-71.0\ngarbage\n2026-05-04T12:00:02Z,abc,-71\n" \
                    "2026-05-04T12:00:04Z,42.0002,-71.0\n"
    log = read_drive_log(_write(tmp_path, body))
    assert len(log.waypoints) == 2 and log.bad_lines == [3, 4]
    assert "2 unparseable line(s): 3, 4" in log.problems()[0]


def test_duplicates_out_of_order_and_jumps_are_flagged_and_kept(tmp_path):
    rows = ["2026-05-04T12:00:00Z,42.00000,-71.0", "2026-05-04T12:00:04Z,42.00020,-71.0",
            "2026-05-04T12:00:02Z,42.00010,-71.0",  # out of order
            "2026-05-04T12:00:04Z,42.00020,-71.0",  # duplicate time
            "2026-05-04T12:00:06Z,42.10000,-71.0",  # 11 km in 2 s
            "2026-05-04T12:00:08Z,42.00040,-71.0"]
    log = read_drive_log(_write(tmp_path, HEADER + "\n".join(rows) + "\n"))
    flags = [(w.seq, w.flag, w.usable) for w in log.waypoints]
    assert flags == [(0, "ok", True), (2, "out_of_order", True), (1, "ok", True),
                     (3, "duplicate", False), (4, "jump", False), (5, "ok", True)]


def test_gpx_track_points(tmp_path):
    gpx = """<?xml version="1.0"?><gpx xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>
      <trkpt lat="51.5" lon="-0.12"><time>2026-05-04T12:00:00Z</time></trkpt>
      <trkpt lat="51.5001" lon="-0.12"><time>2026-05-04T12:00:02Z</time></trkpt>
      </trkseg></trk></gpx>"""
    log = read_drive_log(_write(tmp_path, gpx, "track.gpx"))
    assert [(w.lat_deg, w.lon_deg) for w in log.waypoints] == [(51.5, -0.12), (51.5001, -0.12)]


@pytest.mark.parametrize("body, message", [
    ("", "empty file"), ("when,where\n1,2\n", "lacks a time, lat or lon column"),
    (HEADER + "x,y,z\n", "no parseable waypoints"),
])
def test_unusable_logs_name_the_file_and_problem(tmp_path, body, message):
    path = _write(tmp_path, body)
    with pytest.raises(DriveLogError, match=message) as err:
        read_drive_log(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_speed_column_is_converted_to_mps(tmp_path):
    log = read_drive_log(_write(tmp_path, "time,latitude,longitude,speed_kmh\n"
                                          "2026-05-04T12:00:00+02:00,42,-71,36\n"))
    assert log.waypoints[0].log_speed_mps == pytest.approx(10.0)
    assert log.waypoints[0].ts_utc.hour == 10
