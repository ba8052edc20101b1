"""The command contract: sql formats, catalog export, marks, overlay read, headpose."""

from __future__ import annotations

import json
import subprocess
import sys

import duckdb

from drivelake.cli import main


def test_sql_formats(ingested, capsys):
    q = "SELECT participant_id, scene_frames FROM drives ORDER BY 1"
    assert main(["sql", q, "--lake", str(ingested), "--format", "json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rows == [{"participant_id": "P01", "scene_frames": 180},
                    {"participant_id": "P02", "scene_frames": 180}]
    assert main(["sql", q, "--lake", str(ingested), "--format", "csv"]) == 0
    assert capsys.readouterr().out.splitlines() == ["participant_id,scene_frames", "P01,180",
                                                    "P02,180"]
    assert main(["sql", q, "--lake", str(ingested)]) == 0
    assert "(2 rows)" in capsys.readouterr().out


def test_bad_query_is_one_line_error(ingested, capsys):
    assert main(["sql", "SELECT nope FROM drives", "--lake", str(ingested)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: query failed") and "\n" not in err


def test_lake_from_environment(ingested, monkeypatch, capsys):
    monkeypatch.setenv("DRIVELAKE_LAKE", str(ingested))
    assert main(["sql", "SELECT count(*) AS n FROM drives", "--format", "csv"]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "2"


def test_catalog_export_opens_in_duckdb(ingested, tmp_path, capsys):
    out = tmp_path / "study.duckdb"
    assert main(["catalog", "export", str(out), "--lake", str(ingested)]) == 0
    con = duckdb.connect(str(out), read_only=True)
    assert con.execute("SELECT count(*) FROM frames").fetchone()[0] == 720


def test_mark_import_and_bad_marks(tmp_path, capsys):
    lake = tmp_path / "lake"
    good = tmp_path / "good.csv"
    good.write_text("mark_id,lat,lon\nA,42.1,-71.1\n")
    assert main(["mark", "import", str(good), "--lake", str(lake)]) == 0
    bad = tmp_path / "bad.csv"
    bad.write_text("mark_id,lat,lon\nA,x,1\n")
    assert main(["mark", "import", str(bad), "--lake", str(lake)]) == 1
    assert capsys.readouterr().err.strip().startswith(f"error: {bad}: line 2")


def test_overlay_read_json_on_a_simulated_video(cohort, capsys):
    video = cohort / "P01" / "drive_01" / "scene.mp4"
    profile = cohort / "P01" / "profile.toml"
    assert main(["overlay", "read", str(video), "--profile", str(profile), "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(records) == 180 and set(records[0]) == {"frame", "time", "speed_mps",
                                                       "time_conf", "speed_conf"}
    assert all(r["time"] and r["speed_mps"] is not None for r in records)
    assert all(0.6 <= r["time_conf"] <= 1 and 0.6 <= r["speed_conf"] <= 1 for r in records)


def test_overlay_detect_proposes_a_profile_section_that_reads(cohort, tmp_path, capsys):
    video = cohort / "P02" / "drive_01" / "scene.mp4"  # 12 h clock, M/D/Y, mph
    assert main(["overlay", "detect", str(video)]) == 0
    proposed = capsys.readouterr().out
    assert 'speed_unit = "mph"' in proposed and 'date_order = "MDY"' in proposed
    profile = tmp_path / "p.toml"
    profile.write_text('time_zone = "UTC"\n' + proposed)
    assert main(["overlay", "read", str(video), "--profile", str(profile), "--json"]) == 0
    assert all(json.loads(line)["time"] for line in capsys.readouterr().out.splitlines())


def test_overlay_read_of_a_missing_file_is_one_line(tmp_path, capsys):
    assert main(["overlay", "read", str(tmp_path / "nope.mp4"), "--profile",
                 str(tmp_path / "p.toml")]) == 1
    assert "\n" not in capsys.readouterr().err.strip()


def test_console_script_help():
    proc = subprocess.run([sys.executable, "-m", "drivelake.cli", "--help"], capture_output=True,
                          text=True)
    assert proc.returncode == 0 and "ingest" in proc.stdout


def test_sql_with_a_parameter_file_and_a_broken_one(ingested, tmp_path, capsys):
    good = tmp_path / "region.toml"
    good.write_text("approach_zone_m = 25\n")
    assert main(["sql", "SELECT param('approach_zone_m') AS v", "--lake", str(ingested),
                 "--params", str(good), "--format", "csv"]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "25.0"
    bad = tmp_path / "bad.toml"
    bad.write_text("approach_zone = 25\n")
    assert main(["sql", "SELECT 1", "--lake", str(ingested), "--params", str(bad)]) == 1
    assert "[approach_zone] unknown parameter" in capsys.readouterr().err


def test_detect_json_on_the_nextbase_frame(capsys):
    from tests.conftest import NEXTBASE_JPG, need_real

    assert main(["detect", str(need_real(NEXTBASE_JPG)), "--json"]) == 0
    [record] = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert record["frame"] == 0 and any(d["class"] == "car" for d in record["detections"])
    assert set(record["detections"][0]) == {"class", "score", "x0_px", "y0_px", "x1_px", "y1_px"}


def test_detect_with_a_missing_user_model_is_one_line(tmp_path, cohort, capsys):
    profile = tmp_path / "p.toml"
    profile.write_text('[processors.objects]\nbackend = "yolo"\nmodel_path = "/nope/yolo.onnx"\n')
    video = cohort / "P01" / "drive_01" / "scene.mp4"
    assert main(["detect", str(video), "--profile", str(profile)]) == 1
    assert capsys.readouterr().err.strip() == "error: /nope/yolo.onnx: YOLO model not found"


def test_headpose_command_prints_one_json_object_per_frame_of_a_video(tmp_path, capsys):
    """A short simulated cabin clip through `drivelake headpose --json`."""
    import numpy as np

    from drivelake.media.encode import H264Writer
    from drivelake.sim.cabin import CabinRenderer
    from tests.conftest import need_models

    need_models()
    clip = tmp_path / "cabin.mp4"
    renderer = CabinRenderer(640, 360, np.random.default_rng(1))
    writer = H264Writer(clip, 30.0, 640, 360)
    for yaw_deg in (0, 0, 40, 40):
        writer.write(renderer.render(yaw_deg))
    writer.close()
    profile = tmp_path / "profile.toml"
    profile.write_text("[cabin]\nsize_px = [640, 360]\n[cabin.head_crop]\n"
                       "box_px = [168, 76, 370, 227]\n")
    assert main(["headpose", str(clip), "--profile", str(profile), "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["frame"] for r in rows] == [0, 1, 2, 3]
    assert {"yaw_deg", "pitch_deg", "roll_deg", "score"} <= set(rows[0])
    assert abs(rows[0]["yaw_deg"]) < 15 and rows[3]["yaw_deg"] > 20


def test_headpose_command_names_a_missing_file(tmp_path, capsys):
    assert main(["headpose", str(tmp_path / "none.png")]) == 1
    assert "none.png" in capsys.readouterr().err


def test_sim_refuses_a_non_positive_segment_length(tmp_path, capsys):
    assert main(["sim", str(tmp_path / "out"), "--segment", "0"]) == 2
    assert "--segment 0.0: need a positive number of seconds" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
