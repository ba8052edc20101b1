"""`process` end to end: one decode feeds every processor, runs are recorded, current is skipped."""

from __future__ import annotations

import shutil

import pytest

from drivelake.processors.engine import merge_windows, plan, run
from drivelake.processors.motion import Motion
from drivelake.warehouse import Lake, connect


@pytest.fixture
def lake(ingested, tmp_path) -> Lake:
    root = tmp_path / "lake"
    shutil.copytree(ingested, root)
    return Lake(root)


def test_windows_merge_where_they_overlap():
    assert merge_windows([(50, 80), (0, 10), (70, 120), (121, 130), (200, 210)]) == \
        [(0, 10), (50, 130), (200, 210)]


def test_process_writes_every_processor_table_and_records_runs(lake):
    assert run(lake, only=["stoplines", "motion"], workers=2, echo=lambda _l: None,
               progress=False) == 0
    con = connect(lake)
    motion = con.execute("SELECT drive_id, count(*), min(frame), max(frame) FROM motion "
                         "GROUP BY 1 ORDER BY 1").fetchall()
    assert [(m[1], m[2], m[3]) for m in motion] == [(179, 1, 179)] * 2  # no marks: whole drives
    runs = con.execute("SELECT step, status, count(*) FROM runs WHERE step != 'ingest' "
                       "GROUP BY ALL ORDER BY ALL").fetchall()
    assert runs == [("derive", "ok", 4), ("motion", "ok", 2), ("stoplines", "ok", 2)]
    prov = con.execute("SELECT DISTINCT processor FROM motion").fetchall()
    assert prov == [(f"motion:{Motion.version}",)]


def test_a_second_run_skips_what_is_current_and_force_redoes_it(lake):
    run(lake, only=["motion"], echo=lambda _l: None, progress=False)
    jobs, notes, _ = plan(lake, only=["motion"])
    assert jobs == [] and all(n.endswith("current") for n in notes)
    assert len(plan(lake, only=["motion"], force=True)[0]) == 2
    assert len(plan(lake, only=["motion", "stoplines"])[0]) == 2  # stoplines never ran


def test_a_broken_profile_fails_that_drive_by_file_and_key_and_the_others_run(lake, cohort):
    profile = lake.read("drives").to_pylist()[0]["profile_file"]
    broken = lake.root / "broken.toml"
    text = open(profile).read()
    start = text.index("[scene.stopline]")
    end = text.index("\n", text.index("box_px", start))
    broken.write_text(text[:start] + "[scene.stopline]\nbox_px = [0, 9000, 10, 9100]" + text[end:])
    # point one drive at the broken profile (as if the profile had been edited)
    import pyarrow.parquet as pq

    path = next(p for p in lake.files("drives") if "P01" in str(p))
    table = pq.read_table(path, partitioning=None)
    table = table.set_column(table.schema.get_field_index("profile_file"), "profile_file",
                             [[str(broken)]])
    pq.write_table(table, path)
    lines = []
    assert run(lake, only=["stoplines", "motion"], echo=lines.append, progress=False) == 2
    errors = [line for line in lines if line.startswith("error:")]
    assert len(errors) == 2 and all("broken.toml: [scene.stopline.box_px]" in e for e in errors)
    con = connect(lake)
    assert con.execute("SELECT count(DISTINCT drive_id) FROM motion").fetchone() == (1,)
    assert con.execute("SELECT count(*) FROM runs WHERE status = 'failed'").fetchone() == (2,)


def test_unknown_processor_name_is_refused(lake):
    with pytest.raises(ValueError, match="unknown processor 'flow'"):
        plan(lake, only=["flow"])


def test_objects_processor_writes_detections_with_the_detector_named(lake):
    assert run(lake, only=["objects"], echo=lambda _l: None, progress=False) == 0
    con = connect(lake)
    detectors = con.execute("SELECT DISTINCT detector, every_n_frames FROM objects").fetchall()
    assert detectors == [("yolox-onnx:yolox_nano.onnx+3-upper-tiles", 3)]
    assert con.execute("SELECT count(*) FROM objects WHERE frame % 3 <> 0").fetchone() == (0,)
    tracked = con.execute("SELECT count(*), min(n_detections) FROM object_tracks").fetchone()
    linked = con.execute("SELECT count(DISTINCT (drive_id, track_no)) FROM objects "
                         "WHERE track_no IS NOT NULL").fetchone()
    assert tracked[0] == linked[0] and (tracked[0] == 0 or tracked[1] >= 3)
    assert con.execute("SELECT count(*) FROM runs WHERE step = 'objects' AND status = 'ok'"
                       ).fetchone() == (2,)


def test_only_the_frames_a_processor_looks_at_are_converted_to_colour(lake, monkeypatch):
    """Objects on every 3rd frame, with stoplines and motion on every frame in luma: the engine
    converts a third of the scene frames to BGR, not all of them."""
    from drivelake.media.video import Frame

    converted: list[int] = []
    original = Frame.bgr
    monkeypatch.setattr(Frame, "bgr", lambda self: converted.append(self.index) or original(self))
    assert run(lake, only=["objects", "stoplines", "motion"], force=True,
               echo=lambda _l: None, progress=False) == 0
    n_frames = connect(lake).execute("SELECT count(*) FROM frames WHERE camera = 'scene'"
                                     ).fetchone()[0]
    assert converted and all(index % 3 == 0 for index in converted)
    assert len(converted) == pytest.approx(n_frames / 3, abs=2)


def test_a_corrupt_scene_video_is_reported_and_the_other_drives_complete(lake, tmp_path):
    import pyarrow.parquet as pq

    path = next(p for p in lake.files("drives") if "P01" in str(p))
    table = pq.read_table(path, partitioning=None)
    [video] = table.column("scene_files").to_pylist()[0]
    broken = tmp_path / "broken_scene.mp4"
    data = open(video, "rb").read()
    third = len(data) // 3  # the middle third zeroed: the index survives, the frames do not
    broken.write_bytes(data[:third] + bytes(third) + data[2 * third:])
    table = table.set_column(table.schema.get_field_index("scene_files"), "scene_files",
                             [[[str(broken)]]])
    pq.write_table(table, path)
    lines = []
    run(lake, only=["stoplines", "motion"], echo=lines.append, progress=False)
    con = connect(lake)
    p01 = con.execute("SELECT step, status, message FROM runs WHERE participant_id = 'P01' "
                      "AND step IN ('stoplines', 'motion')").fetchall()
    assert len(p01) == 2
    # the frames before the damage are kept, and the warning names the file, window and frame
    assert all(status == "ok" and "broken_scene.mp4: decode failed near frame" in message
               for _, status, message in p01)
    assert sum("warning" in line and "window 0-" in line for line in lines) == 2
    last = con.execute("SELECT max(frame) FROM motion WHERE participant_id = 'P01'").fetchone()[0]
    assert 0 < last < int(p01[0][2].split("near frame ")[1].split()[0])
    assert con.execute("SELECT count(*) FROM runs WHERE participant_id = 'P02' "
                       "AND status = 'ok'").fetchone()[0] >= 2
    assert con.execute("SELECT count(*) FROM motion WHERE participant_id = 'P02'").fetchone()[0] > 0


def _narrow_box(text: str, after: str, key: str, by_px: float) -> str:
    """The profile text with the first `key = [x0, y0, x1, y1]` after `after` narrowed."""
    start = text.index(key, text.index(after))
    line = text[start:text.index("\n", start)]
    x0, y0, x1, y1 = (float(v) for v in line.split("[")[1].rstrip("]").split(","))
    return text.replace(line, f"{key} = [{x0 + by_px}, {y0}, {x1 - by_px}, {y1}]")


def test_an_roi_edit_makes_stoplines_stale_and_an_overlay_edit_makes_ingest_stale(cohort_copy,
                                                                                  tmp_path):
    from drivelake.ingest.pipeline import ingest

    lake = Lake(tmp_path / "lake")
    quiet = {"echo": lambda _l: None, "progress": False}
    ingest(cohort_copy, lake, **quiet)
    assert run(lake, only=["stoplines", "motion"], **quiet) == 0
    profile = cohort_copy / "P01" / "profile.toml"
    profile.write_text(_narrow_box(profile.read_text(), "[scene.stopline]", "box_px", 10))
    jobs, notes, _ = plan(lake, only=["stoplines", "motion"])
    assert [(j.participant_id, j.processors) for j in jobs] == [("P01", ["stoplines"])]
    assert len(notes) == 1 and notes[0].startswith("P02") and notes[0].endswith("current")
    again = ingest(cohort_copy, lake, **quiet)
    assert len(again.current) == 2 and not again.ingested  # the frames are as they were
    profile.write_text(_narrow_box(profile.read_text(), "[scene.overlay]", "speed_box_px", 2))
    again = ingest(cohort_copy, lake, **quiet)
    assert [d.split("_")[0] for d in again.ingested] == ["P01"] and len(again.current) == 1
