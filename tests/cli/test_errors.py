"""Every error path of the command line: one line naming the file or key and what to do, and
an exit code that says whether the work failed; a killed writer leaves the lake readable."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drivelake.cli import main
from drivelake.warehouse import TABLES, Lake, connect


def _one_line_error(capsys, *needles: str) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(err) >= 1, "no error line"
    assert all(n in err[0] for n in needles), err[0]
    return err[0]


@pytest.mark.parametrize("argv", [
    ["sql", "SELECT 1"], ["status"], ["process"], ["catalog", "export", "x.duckdb"],
    ["evaluate", "--truth", "t.csv"], ["view", "some_visit"],
])
def test_every_reading_command_refuses_a_lake_that_is_not_there(tmp_path, capsys, argv):
    typo = tmp_path / "typo"
    assert main([*argv, "--lake", str(typo)]) == 1
    _one_line_error(capsys, str(typo), "no lake here")
    assert not typo.exists()


def test_a_file_given_as_the_lake_is_named(tmp_path, capsys):
    file = tmp_path / "lake.txt"
    file.write_text("not a lake")
    assert main(["sql", "SELECT 1", "--lake", str(file)]) == 1
    _one_line_error(capsys, str(file), "a file, not a lake folder")
    assert main(["mark", "import", str(file), "--lake", str(file)]) == 1
    _one_line_error(capsys, "a file, not a lake folder")


def test_a_lake_that_cannot_be_written_is_named(tmp_path, capsys, monkeypatch):
    good = tmp_path / "good.csv"
    good.write_text("mark_id,lat,lon\nA,42.1,-71.1\n")
    blocked = tmp_path / "file"
    blocked.write_text("")
    assert main(["mark", "import", str(good), "--lake", str(blocked / "lake")]) == 1
    _one_line_error(capsys, "cannot write to the lake")
    lake = tmp_path / "readonly"
    lake.mkdir()
    real_open = open

    def read_only(path, mode="r", *args, **kwargs):  # what a read-only mount answers (root
        if any(m in mode for m in "wa+") and str(path).startswith(str(lake)):  # ignores chmod)
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr("builtins.open", read_only)
    assert main(["mark", "import", str(good), "--lake", str(lake)]) == 1
    _one_line_error(capsys, str(lake), "cannot write to the lake (Permission denied)")


def test_dask_executor_without_the_extra_names_the_extra(ingested, tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    assert main(["process", "--executor", "dask", "--lake", str(ingested)]) == 2
    _one_line_error(capsys, "pip install 'drivelake[dask]'")


def _break_profile(folder: Path, old: str, new: str) -> None:
    profile = folder / "profile.toml"
    profile.write_text(profile.read_text().replace(old, new, 1))


def test_ingest_exits_non_zero_when_a_drive_failed_and_ingests_the_rest(cohort_copy, tmp_path,
                                                                        capsys):
    _break_profile(cohort_copy / "P02", "[scene.stopline]", "[scene.stopln]")
    assert main(["ingest", str(cohort_copy), "--lake", str(tmp_path / "lake"), "--quiet"]) == 1
    line = _one_line_error(capsys, "P02/profile.toml", "[scene.stopln] unknown key")
    assert "\n" not in line
    con = connect(tmp_path / "lake")
    assert con.execute("SELECT participant_id FROM drives").fetchall() == [("P01",)]


def test_a_wrong_processor_parameter_is_named_at_ingest(cohort_copy, tmp_path, capsys):
    profile = cohort_copy / "P01" / "profile.toml"
    profile.write_text(profile.read_text() + '\n[processors.objects]\nmin_score = "high"\n')
    assert main(["ingest", str(cohort_copy), "--lake", str(tmp_path / "lake"), "--quiet"]) == 1
    _one_line_error(capsys, "[processors.objects.min_score] must be a number, got 'high'")


def test_a_drive_without_a_cabin_is_no_input_not_a_failure(cohort_copy, tmp_path, capsys):
    for participant in ("P01", "P02"):
        profile = cohort_copy / participant / "profile.toml"
        text = profile.read_text()
        profile.write_text(text[:text.index("[cabin]")])  # a scene camera alone
        for video in (cohort_copy / participant).glob("*/cabin*"):
            video.unlink()
    lake = tmp_path / "lake"
    assert main(["ingest", str(cohort_copy), "--lake", str(lake), "--quiet"]) == 0
    assert main(["process", "--only", "headpose", "--lake", str(lake), "--quiet"]) == 0
    assert main(["process", "--only", "headpose", "--lake", str(lake), "--quiet"]) == 0  # current
    assert "current" in capsys.readouterr().err
    runs = connect(lake).execute("SELECT DISTINCT status, message FROM runs "
                                 "WHERE step = 'headpose'").fetchall()
    assert runs == [("no_input", "no cabin video")]
    assert main(["status", "--lake", str(lake)]) == 0
    out = capsys.readouterr().out
    assert "no_input" in out and "processor runs:" in out


def _killed(argv: list[str], after_s: float) -> None:
    """Run a drivelake command and kill -9 it after `after_s` seconds."""
    proc = subprocess.Popen([sys.executable, "-m", "drivelake.cli", *argv],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
                            start_new_session=True)
    time.sleep(after_s)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _every_table_reads(lake: Path) -> None:
    con = connect(lake)
    for name in [*TABLES, "visit_summary", "bounds"]:
        con.execute(f"SELECT count(*) FROM {name}").fetchone()


def test_kill_9_during_ingest_and_process_leaves_every_table_readable(cohort, ingested, tmp_path):
    lake = tmp_path / "lake"
    _killed(["ingest", str(cohort), "--lake", str(lake), "--quiet"], after_s=6.0)
    if lake.exists():
        _every_table_reads(lake)
    assert main(["ingest", str(cohort), "--lake", str(lake), "--quiet"]) == 0
    assert len(Lake(lake).files("drives")) == 2
    processed = tmp_path / "processed"
    shutil.copytree(ingested, processed)
    _killed(["process", "--only", "stoplines,motion", "--lake", str(processed), "--quiet"],
            after_s=6.0)
    _every_table_reads(processed)
    assert main(["process", "--only", "stoplines,motion", "--lake", str(processed), "--quiet"]) == 0
    assert not list(processed.rglob(".*.tmp"))
    con = connect(processed)
    assert con.execute("SELECT count(DISTINCT drive_id) FROM motion").fetchone() == (2,)


def test_a_detector_model_of_the_wrong_layout_fails_objects_alone_naming_the_file(
        cohort_copy, tmp_path, capsys):
    import numpy as np

    from tests.processors.test_detectors import _constant_model

    model = tmp_path / "v8.onnx"
    _constant_model(model, np.zeros((1, 84, 3)))  # an Ultralytics v8 layout, not YOLOX's
    profile = cohort_copy / "P01" / "profile.toml"
    profile.write_text(profile.read_text()
                       + f'\n[processors.objects]\nbackend = "yolox"\nmodel_path = "{model}"\n')
    lake = tmp_path / "lake"
    assert main(["ingest", str(cohort_copy), "--lake", str(lake), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["process", "--only", "objects,stoplines", "--lake", str(lake), "--quiet"]) == 1
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "v8.onnx" in line]
    assert lines and "is not the YOLOX layout" in lines[0], err
    runs = connect(lake).execute("SELECT participant_id, step, status FROM runs WHERE step IN "
                                 "('objects', 'stoplines') ORDER BY ALL").fetchall()
    assert runs == [("P01", "objects", "failed"), ("P01", "stoplines", "ok"),
                    ("P02", "objects", "ok"), ("P02", "stoplines", "ok")]
