"""Drive logs: CSV/GPX parsing, junk lines reported, repairs flagged not dropped."""

import pytest

from drivelake.ingest.drivelog import DriveLogError, read_drive_log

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
    assert len(log.waypoints) == 2 and [n for n, _ in log.rejected] == [3, 4]
    assert log.problems()[0].endswith(
        "2 line(s) rejected: line 3 (1 field(s), the header has 3); "
        "line 4 (could not convert string to float: 'abc')")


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
    ("", "empty file"),
    ("when,where\n1,2\n", "no header row with a time, latitude and longitude column"),
    (HEADER + "x,y,z\n", "no parseable waypoints .1 line.s. rejected: line 2 .time 'x' is not"),
    ("$GPGGA,120000,4200.0,N,07100.0,W,1,08,0.9,10,M,,,,*47\n", "without RMC sentences"),
    ("<gpx><trk>", "not valid GPX"),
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


def test_header_error_lists_the_accepted_names(tmp_path):
    with pytest.raises(DriveLogError) as err:
        read_drive_log(_write(tmp_path, "when,where\n1,2\n"))
    for name in ("ts_utc", "gps_time", "latitude", "long", "speed"):
        assert name in str(err.value)


def test_preamble_bracketed_units_and_time_utc_header(tmp_path):
    body = ("RawGPS\nlogger v2.1, serial 1234\n"
            "Time (UTC),Lat,Long,Speed (km/h),Alt [m]\n"
            "2026-05-04 12:00:00,42.0,-71.0,36,10\n"
            "2026/05/04 12:00:02,42.0001,-71.0,54,10\n")
    log = read_drive_log(_write(tmp_path, body))
    assert [(w.ts_utc.second, w.log_speed_mps) for w in log.waypoints] == [
        (0, pytest.approx(10.0)), (2, pytest.approx(15.0))]
    assert log.problems() == []


@pytest.mark.parametrize("header, stamps", [
    ("GPS Time,latitude,longitude,speed_mph", ("1777896000000", "1777896002000")),  # Unix ms
    ("unix_time (s),LAT,LON,speed_mph", ("1777896000", "1777896002.0")),
    ("timestamp_ms,lat,lng,speed_mph", ("1777896000000", "1777896002000")),
])
def test_unix_seconds_and_milliseconds(tmp_path, header, stamps):
    body = f"{header}\n{stamps[0]},42.0,-71.0,10\n{stamps[1]},42.0001,-71.0,20\n"
    log = read_drive_log(_write(tmp_path, body))
    assert [w.ts_utc.isoformat() for w in log.waypoints] == [
        "2026-05-04T12:00:00+00:00", "2026-05-04T12:00:02+00:00"]
    assert log.waypoints[1].log_speed_mps == pytest.approx(8.9408)


def test_semicolons_decimal_commas_and_separate_date_column(tmp_path):
    body = "Date;Time;Latitude;Longitude;Speed [m/s]\n04.05.2026;x;42,0;-71,0;3,5\n" \
           "2026-05-04;12:00:02;42,0001;-71,0;4,5\n"
    log = read_drive_log(_write(tmp_path, body))
    assert [(w.ts_utc.isoformat(), w.lat_deg, w.log_speed_mps) for w in log.waypoints] == [
        ("2026-05-04T12:00:02+00:00", 42.0001, 4.5)]
    assert "line 2 (time '04.05.2026Tx' is not ISO 8601" in log.problems()[0]


def test_elapsed_seconds_are_not_taken_for_clock_times(tmp_path):
    with pytest.raises(DriveLogError, match="not a clock time"):
        read_drive_log(_write(tmp_path, "time,lat,lon\n0.0,42,-71\n2.0,42.0001,-71\n"))


def _nmea(body: str) -> str:
    value = 0
    for char in body:
        value ^= ord(char)
    return f"${body}*{value:02X}"


def test_nmea_rmc_sentences(tmp_path):
    lines = [_nmea("GPGGA,120000.00,4200.000,N,07100.000,W,1,08,0.9,10,M,,,,"),
             _nmea("GPRMC,120000.00,A,4200.000,N,07100.000,W,19.438,90.0,040526,,,A"),
             _nmea("GNRMC,120002.50,A,4200.006,N,07100.000,W,0.0,90.0,040526,,,A"),
             _nmea("GPRMC,120004.00,V,,,,,,,040526,,,N"),
             "$GPRMC,120006.00,A,4200.012,N,07100.000,W,0.0,90.0,040526,,,A*00"]
    log = read_drive_log(_write(tmp_path, "\n".join(lines) + "\n", "track.nmea"))
    assert [(w.ts_utc.isoformat(), round(w.lat_deg, 4), w.lon_deg) for w in log.waypoints] == [
        ("2026-05-04T12:00:00+00:00", 42.0, -71.0),
        ("2026-05-04T12:00:02.500000+00:00", 42.0001, -71.0)]
    assert log.waypoints[0].log_speed_mps == pytest.approx(10.0, abs=1e-3)
    assert [w.log_course_deg for w in log.waypoints] == [90.0, 90.0]  # RMC's track angle
    assert [n for n, _ in log.rejected] == [4, 5]
    assert "no valid fix" in log.problems()[0] and "checksum mismatch" in log.problems()[0]


def test_gpx_speed_read_where_present(tmp_path):
    gpx = """<gpx version="1.0"><trk><trkseg>
      <trkpt lat="51.5" lon="-0.12"><time>2026-05-04T12:00:00Z</time><speed>4.2</speed>
        <course>271.5</course></trkpt>
      <trkpt lat="51.5001" lon="-0.12"><time>2026-05-04T12:00:02Z</time></trkpt>
      <trkpt lat="51.5002" lon="-0.12"></trkpt>
      </trkseg></trk></gpx>"""
    log = read_drive_log(_write(tmp_path, gpx, "track.gpx"))
    assert [w.log_speed_mps for w in log.waypoints] == [4.2, None]
    assert [w.log_course_deg for w in log.waypoints] == [271.5, None]
    assert log.problems() == [
        f"{tmp_path / 'track.gpx'}: 1 point(s) rejected: point 3 (point without <time>)"]


def test_a_course_column_is_read_in_degrees_and_a_blank_or_bad_one_is_none(tmp_path):
    log = read_drive_log(_write(tmp_path, "ts_utc,lat,lon,Speed (km/h),Course (deg)\n"
                                          "2026-05-04T12:00:00Z,42.0,-71.0,36,359.5\n"
                                          "2026-05-04T12:00:01Z,42.0001,-71.0,36,361\n"
                                          "2026-05-04T12:00:02Z,42.0002,-71.0,36,\n"
                                          "2026-05-04T12:00:03Z,42.0003,-71.0,36,n/a\n"))
    assert [w.log_course_deg for w in log.waypoints] == [359.5, 1.0, None, None]
    assert log.rejected == []
    with pytest.raises(DriveLogError, match="course column 'Heading \\(rad\\)' has unit 'rad'"):
        read_drive_log(_write(tmp_path, "ts_utc,lat,lon,Heading (rad)\n"
                                        "2026-05-04T12:00:00Z,42.0,-71.0,1.2\n", "rad.csv"))
