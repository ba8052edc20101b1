"""`drivelake view` writes a recording that Rerun's own reader finds complete and in sync."""

from __future__ import annotations

import collections
import subprocess

import numpy as np
import pyarrow as pa
import pytest
import rerun.chunk as rrc

from drivelake.cli import main
from drivelake.explorer.view import rerun_cli
from drivelake.warehouse import connect
from tests.conftest import simulated_visit


@pytest.fixture(scope="module")
def visit_lake(tmp_path_factory):
    """One simulated 14 s drive with a visit; stoplines and motion run; hand-made objects and
    head pose rows so every overlay has something to show."""
    _src, lake = simulated_visit(tmp_path_factory, "explorer")
    con = connect(lake)
    visit_id, drive_id, first, last = con.execute(
        "SELECT visit_id, drive_id, start_frame, end_frame FROM visits WHERE reason IS NULL "
        "ORDER BY visit_id").fetchone()
    [(pid, day)] = con.execute("SELECT participant_id, drive_date FROM drives").fetchall()
    keys = {"participant_id": pid, "drive_id": drive_id}
    boxes = [{**keys, "frame": k, "det_no": n, "class": cls, "score": 0.8, "x0_px": 10.0 + n,
              "y0_px": 20.0, "x1_px": 40.0, "y1_px": 60.0, "detector": "test"}
             for k, n, cls in ((first + 5, 0, "car"), (first + 5, 1, "stop sign"),
                               (first + 9, 0, "traffic light"), (last + 50, 0, "car"))]
    n_cabin = con.execute("SELECT count(*) FROM frames WHERE camera = 'cabin'").fetchone()[0]
    yaw = [40.0 * np.exp(-0.5 * ((k - 200) / 12) ** 2) for k in range(n_cabin)]
    heads = [{**keys, "frame": k, "yaw_deg": y, "yaw_raw_deg": y, "pitch_deg": 0.0,
              "roll_deg": 0.0, "score": 0.9, "x0_px": 150.0, "y0_px": 80.0, "x1_px": 250.0,
              "y1_px": 200.0, "face_found": True} for k, y in enumerate(yaw)]
    for table, rows in (("objects", boxes), ("headpose", heads)):
        from drivelake.warehouse.schemas import spec
        lake.write_drive(table, pa.Table.from_pylist(rows, schema=spec(table).schema), pid,
                         day, drive_id)
    return lake, visit_id, drive_id, first, last


def _chunks(path):
    rows, boxes, times = collections.Counter(), collections.Counter(), {}
    for chunk in rrc.RrdReader(path).stream():
        entity = chunk.entity_path
        rows[entity] += chunk.num_rows
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if entity == "/scene/video/objects" and name.endswith("centers"):
                boxes[entity] += sum(len(v) for v in batch.column(name).to_pylist() if v)
            if name in ("scene_frame", "ts_utc") and batch.num_rows:
                values = [v for v in batch.column(name).cast(pa.int64()).to_pylist()
                          if v is not None]  # ts_utc in ns
                old = times.get((entity, name), (None, None))
                times[(entity, name)] = (min(values + [old[0]] if old[0] is not None else values),
                                         max(values + [old[1]] if old[1] is not None else values))
    return rows, boxes, times


def test_the_recording_of_a_visit_is_complete_and_matches_the_lake(visit_lake, tmp_path, capsys):
    lake, visit_id, drive_id, first, last = visit_lake
    out = tmp_path / "visit.rrd"
    assert main(["view", visit_id, "--lake", str(lake.root), "--out", str(out)]) == 0
    assert "rerun" in capsys.readouterr().out
    verify = subprocess.run([*rerun_cli(), "rrd", "verify", str(out)], capture_output=True,
                            text=True)
    assert verify.returncode == 0, verify.stderr
    rows, boxes, times = _chunks(out)
    for entity in ("/scene/video", "/cabin/video", "/scene/video/objects", "/cabin/video/head",
                   "/scene/video/stopline_roi", "/signals/speed/speed_mps", "/signals/yaw/yaw_deg",
                   "/signals/motion/m2_px", "/events", "/summary", "/map/waypoints",
                   "/map/track", "/map/marks"):
        assert rows[entity] > 0, entity
    n_frames = last - first + 1
    assert rows["/scene/video"] == n_frames + 1  # the asset, then one reference per frame
    assert times[("/scene/video", "scene_frame")] == (first, last)
    assert boxes["/scene/video/objects"] == 3  # the box outside the window is not shown
    con = connect(lake)
    t0, t1 = con.execute("""SELECT min(ts_utc), max(ts_utc) FROM frames WHERE camera = 'scene'
                            AND frame BETWEEN ? AND ?""", [first, last]).fetchone()
    got0, got1 = times[("/scene/video", "ts_utc")]
    assert abs(got0 / 1e9 - t0.timestamp()) < 1e-3 and abs(got1 / 1e9 - t1.timestamp()) < 1e-3
    n_events = con.execute(f"""
        SELECT (SELECT count(*) FROM head_scans WHERE peak_ts_utc BETWEEN '{t0}' AND '{t1}')
             + (SELECT 2 * count(*) FROM halts WHERE start_frame <= {last} AND end_frame >= {first})
             + (SELECT count(*) FROM stopline_crossings
                WHERE crossing_frame BETWEEN {first} AND {last})
             + (SELECT count(entry_frame) + count(exit_frame) FROM visit_summary
                WHERE visit_id = '{visit_id}')""").fetchone()[0]
    assert rows["/events"] == n_events


def test_a_whole_drive_is_decimated_and_an_unknown_visit_is_named(visit_lake, tmp_path, capsys):
    lake, _visit, drive_id, _first, _last = visit_lake
    out = tmp_path / "drive.rrd"
    assert main(["view", "--drive", drive_id, "--lake", str(lake.root), "--out", str(out)]) == 0
    rows, _boxes, times = _chunks(out)
    assert times[("/scene/video", "scene_frame")][0] == 0
    assert main(["view", "no_such_visit", "--lake", str(lake.root), "--out", str(out)]) == 1
    assert "no_such_visit" in capsys.readouterr().err


def test_serve_listens_on_localhost_only(visit_lake, tmp_path):
    """`--serve` hosts the web viewer (and its gRPC proxy) on 127.0.0.1, never all interfaces."""
    import socket
    import sys
    import time
    import urllib.request

    import psutil

    lake, visit_id, *_ = visit_lake
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "drivelake.cli", "view", visit_id, "--lake",
                             str(lake.root), "--serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                assert urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2).status == 200
                break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("the web viewer did not come up")
        family = psutil.Process(proc.pid)
        listening = [c.laddr for p in [family, *family.children(recursive=True)]
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and all(addr.ip == "127.0.0.1" for addr in listening), listening
    finally:
        for p in psutil.Process(proc.pid).children(recursive=True):
            p.kill()
        proc.kill()
        proc.wait()


def test_object_labels_name_the_track_and_the_lamp():
    from drivelake.explorer.record import object_label

    assert object_label({"class": "car", "score": 0.812, "track_no": 3,
                         "light_state": None}) == "car #3 0.81"
    assert object_label({"class": "traffic light", "score": 0.5, "track_no": None,
                         "light_state": "red"}) == "traffic light red 0.50"


def test_plot_draws_every_panel_of_a_visit(visit_lake, tmp_path, capsys):
    from drivelake.explorer.data import load
    from drivelake.explorer.plot import plot_visit

    lake, visit_id, *_ = visit_lake
    out, missing = plot_visit(load(lake, visit_id=visit_id), tmp_path / "visit.png")
    assert missing == [] and out.stat().st_size > 20_000
    assert main(["plot", visit_id, "--lake", str(lake.root), "--out", str(tmp_path / "v.png")]) == 0
    assert f"wrote {tmp_path / 'v.png'}" in capsys.readouterr().out
    assert main(["plot", "no_such_visit", "--lake", str(lake.root), "--out", "x.png"]) == 1


def test_view_query_writes_one_recording_per_visit(visit_lake, tmp_path, capsys):
    lake, visit_id, *_ = visit_lake
    query = "SELECT visit_id FROM visit_summary WHERE maneuver IS NOT NULL"
    assert main(["view", "--query", query, "--lake", str(lake.root), "--out", str(tmp_path)]) == 0
    assert (tmp_path / f"{visit_id}.rrd").stat().st_size > 0
    assert "1 of 1 visit(s) recorded" in capsys.readouterr().out
    assert main(["view", "--query", "SELECT 1 AS x", "--lake", str(lake.root)]) == 2
    assert main(["view", "--query", "SELECT nope FROM nowhere", "--lake", str(lake.root)]) == 2
