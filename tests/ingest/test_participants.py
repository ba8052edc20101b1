"""participants.csv|toml: validation with a line named, and the table ingest writes."""

from __future__ import annotations

import json

import pytest

from drivelake.ingest.participants import (
    ParticipantsError,
    participants_file,
    read_participants,
)


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_rows_with_group_side_and_free_columns(tmp_path):
    path = _write(tmp_path, "participants.csv",
                  "Participant_ID,Group,Field_Loss_Side,age,site\nP01,vfl,Left,71,Boston\n"
                  "P02,control,,68.5,\n")
    rows = read_participants(path)
    assert [(r["participant_id"], r["group_label"], r["field_loss_side"]) for r in rows] == [
        ("P01", "vfl", "left"), ("P02", "control", None)]
    assert json.loads(rows[0]["attributes_json"]) == {"age": 71, "site": "Boston"}
    assert json.loads(rows[1]["attributes_json"]) == {"age": 68.5, "site": None}


def test_toml_tables_per_participant(tmp_path):
    path = _write(tmp_path, "participants.toml",
                  '[participants.P01]\ngroup = "vfl"\nfield_loss_side = "right"\nage = 70\n'
                  '[participants.P02]\ngroup = "control"\n')
    rows = read_participants(path)
    assert [(r["participant_id"], r["group_label"], r["field_loss_side"]) for r in rows] == [
        ("P01", "vfl", "right"), ("P02", "control", None)]
    assert json.loads(rows[0]["attributes_json"]) == {"age": 70}


@pytest.mark.parametrize("text, message", [
    ("name,group\nP01,vfl\n", "line 2: no participant id"),
    ("id,group\nP01,vfl\nP01,control\n", "line 3: participant 'P01' appears twice"),
    ("id,field_loss\nP01,upper\n", "line 2: field_loss_side 'upper' is not one of"),
    ("id,group\nP 01,vfl\n", "line 2: participant id 'P 01' is not a folder name"),
    ("id,group\nP01,vfl,extra\n", "line 2: more cells than the header has"),
    ("id,group\n", "no participants"),
    ("", "empty"),
])
def test_a_bad_csv_names_the_file_and_the_line(tmp_path, text, message):
    path = _write(tmp_path, "participants.csv", text)
    with pytest.raises(ParticipantsError, match=message) as info:
        read_participants(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_bad_toml_and_two_files_are_named(tmp_path):
    path = _write(tmp_path, "participants.toml", "[participants\n")
    with pytest.raises(ParticipantsError, match="not valid TOML"):
        read_participants(path)
    _write(tmp_path, "participants.toml", 'P01 = "vfl"\n')
    with pytest.raises(ParticipantsError, match=r"\[P01\] must be a table"):
        read_participants(tmp_path / "participants.toml")
    _write(tmp_path, "participants.csv", "id\nP01\n")
    with pytest.raises(ParticipantsError, match="both participants.csv and participants.toml"):
        participants_file(tmp_path)


def test_ingest_writes_the_table_and_a_bad_file_leaves_it_as_it_was(cohort_copy, tmp_path):
    from drivelake.ingest.pipeline import ingest
    from drivelake.warehouse import Lake

    (cohort_copy / "participants.csv").write_text("id,group\nP01,vfl\nP02,control\nP09,vfl\n")
    lake = Lake(tmp_path / "lake")
    lines: list[str] = []
    report = ingest(cohort_copy, lake, progress=False, echo=lines.append)
    assert not report.failed and len(report.ingested) == 2
    assert any("no drives for participant(s) P09" in line for line in lines)
    table = lake.read("participants").to_pylist()
    assert [(r["participant_id"], r["group_label"]) for r in table] == [
        ("P01", "vfl"), ("P02", "control"), ("P09", "vfl")]
    written = lake.files("participants")[0].stat().st_mtime_ns
    ingest(cohort_copy, lake, progress=False, echo=lines.append)
    assert lake.files("participants")[0].stat().st_mtime_ns == written  # unchanged: kept
    (cohort_copy / "participants.csv").write_text("id,field_loss\nP01,upper\n")
    lines.clear()
    report = ingest(cohort_copy, lake, progress=False, echo=lines.append)
    assert len(report.failed) == 1 and "participants.csv: line 2" in report.failed[0]
    assert [line for line in lines if line.startswith("error:")] == [f"error: {report.failed[0]}"]
    assert lake.read("participants").num_rows == 3  # the last good version stands
