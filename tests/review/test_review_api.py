"""The review app's API: blind visits, atomic and versioned saves, clear refusals."""

from __future__ import annotations

import json

import pytest
from starlette.testclient import TestClient

from drivelake.review.app import ReviewConfig, create_app
from drivelake.warehouse import connect
from tests.review.conftest import copy_lake

LOCAL = "http://127.0.0.1"


def client(study, tmp_path, **kw) -> TestClient:
    given = {"lake": study.lake, "truth": tmp_path / "truth",
             "marks_out": tmp_path / "marks.geojson", "osm": study.src / "map.osm",
             "proposed": study.proposed, "reviewer": "ann"} | kw
    config = ReviewConfig(**given)
    return TestClient(create_app(config), base_url=LOCAL)


def first_visit(study) -> dict:
    [row] = connect(study.lake).execute("""
        SELECT visit_id, start_frame, end_frame FROM visits WHERE start_frame IS NOT NULL
        ORDER BY visit_id LIMIT 1""").fetchall()
    return dict(zip(("visit_id", "start_frame", "end_frame"), row, strict=True))


def test_another_host_name_is_refused(study, tmp_path):
    """A page elsewhere that rebinds its name to 127.0.0.1 cannot reach the app."""
    api = client(study, tmp_path)
    assert api.get("/api/settings").status_code == 200
    assert api.get("/api/settings", headers={"host": "evil.example"}).status_code == 400


def test_the_visit_list_and_clip_are_blind(study, tmp_path):
    api = client(study, tmp_path)
    visits = api.get("/api/visits").json()["visits"]
    n_windows = connect(study.lake).execute(
        "SELECT count(*) FROM visits WHERE start_frame IS NOT NULL").fetchall()[0][0]
    assert len(visits) == n_windows > 0
    clip = api.get(f"/api/visits/{visits[0]['visit_id']}").json()
    for hidden in ("signage", "maneuver", "entry_frame", "exit_frame", "entry_rule"):
        assert hidden not in visits[0] and hidden not in clip
    assert len(clip["cabin_frames"]) == clip["end_frame"] - clip["start_frame"] + 1
    frame = api.get(f"/api/visits/{clip['visit_id']}/scene/{clip['start_frame']}.jpg")
    assert frame.status_code == 200 and frame.content[:2] == b"\xff\xd8"  # a JPEG
    per = api.get("/api/visits", params={"per_signage": 1, "seed": 3}).json()["visits"]
    assert 1 <= len(per) <= 3  # at most one per estimated signage
    bad = api.get("/api/visits", params={"where": "no_such_column = 1"})
    assert bad.status_code == 400 and "no_such_column" in bad.json()["error"]


def test_a_saved_annotation_reveals_the_estimate_and_a_late_one_is_refused(study, tmp_path):
    api = client(study, tmp_path)
    visit = first_visit(study)
    note = {"visit_id": visit["visit_id"], "annotator": "ann", "replaces": None,
            "signage": "stop_sign", "maneuver": "straight",
            "entry_frame": visit["start_frame"] + 5, "exit_frame": visit["start_frame"] + 20}
    saved = api.post("/api/annotations", json=note)
    assert saved.status_code == 200, saved.text
    assert set(saved.json()["estimate"]) >= {"signage", "entry_frame", "exit_frame"}
    truth = (tmp_path / "truth" / "visits.csv").read_text()
    # a second annotator who opened the visit before the first saved
    late = api.post("/api/annotations", json={**note, "annotator": "bob"})
    assert late.status_code == 409 and "ann" in late.json()["error"]
    assert (tmp_path / "truth" / "visits.csv").read_text() == truth
    # one who reloaded it replaces the row
    again = {**note, "annotator": "bob", "replaces": saved.json()["saved"]["annotated_at"]}
    assert api.post("/api/annotations", json=again).status_code == 200
    rows = (tmp_path / "truth" / "visits.csv").read_text().splitlines()
    assert len(rows) == 2 and ",bob," in rows[1]
    # skipping it moves the row to skipped.csv
    skip = {"visit_id": visit["visit_id"], "annotator": "bob", "skip_reason": "glare",
            "replaces": api.get(f"/api/visits/{visit['visit_id']}").json()["saved"]
            ["annotated_at"]}
    assert api.post("/api/annotations", json=skip).status_code == 200
    assert len((tmp_path / "truth" / "visits.csv").read_text().splitlines()) == 1
    assert "glare" in (tmp_path / "truth" / "skipped.csv").read_text()


def test_bad_annotations_save_nothing(study, tmp_path, capsys):
    api = client(study, tmp_path)
    visit = first_visit(study)
    good = {"visit_id": visit["visit_id"], "annotator": "ann", "signage": "none",
            "maneuver": "left", "entry_frame": visit["start_frame"],
            "exit_frame": visit["start_frame"] + 3}
    gone = api.post("/api/annotations", json={**good, "visit_id": "P09_gone_1"})
    assert gone.status_code == 404
    assert "P09_gone_1" in gone.json()["error"] and "no longer in the lake" in gone.json()["error"]
    assert "no longer in the lake" in capsys.readouterr().err  # and on the command line
    for change, words in (({"exit_frame": visit["start_frame"] - 1}, "before exit"),
                          ({"signage": "yield"}, "signage"), ({"annotator": " "}, "who you are"),
                          ({"entry_frame": None}, "entry")):
        answer = api.post("/api/annotations", json={**good, **change})
        assert answer.status_code == 400 and words in answer.json()["error"], answer.text
    not_json = api.post("/api/annotations", content=json.dumps(good),
                        headers={"content-type": "text/plain"})
    assert not_json.status_code == 400
    assert not (tmp_path / "truth" / "visits.csv").exists()


def test_marks_save_is_atomic_and_refuses_a_concurrent_edit(study, tmp_path):
    from drivelake.ingest.marks import import_marks, read_marks

    api = client(study, tmp_path)
    page = api.get("/api/marks").json()
    assert page["problems"] == [] and page["roads"] and page["tracks"] and page["proposed"]
    first, second = page["proposed"]
    rejecting = {"revision": page["revision"], "reviewer": "bob",
                 "marks": [{**first, "decision": "accepted"}],
                 "rejected": [{"mark_id": second["mark_id"], "reason": "no junction"}]}
    saved = api.post("/api/marks", json=rejecting)
    assert saved.status_code == 200, saved.text
    out = tmp_path / "marks.geojson"
    assert [m["mark_id"] for m in read_marks(out)] == [first["mark_id"]]
    assert json.loads(out.read_text())["drivelake"]["rejected"][0]["reason"] == "no junction"
    # on second thought, the second is moved onto the junction it meant
    body = {"revision": saved.json()["revision"], "reviewer": "ann",
            "marks": [{**first, "decision": "accepted"},
                      {**second, "lat": second["lat"] + 1e-4, "decision": "moved"}],
            "rejected": []}
    saved = api.post("/api/marks", json=body)
    assert saved.status_code == 200, saved.text
    marks = {m["mark_id"]: m for m in read_marks(out)}
    assert set(marks) == {first["mark_id"], second["mark_id"]}
    assert marks[second["mark_id"]]["lat_deg"] == pytest.approx(second["lat"] + 1e-4)
    doc = json.loads(out.read_text())
    by = {f["properties"]["mark_id"]: f["properties"]["reviewed_by"] for f in doc["features"]}
    assert by == {first["mark_id"]: "bob", second["mark_id"]: "ann"}  # unchanged keeps its own
    assert doc["drivelake"]["rejected"] == []
    # someone edits the file by hand; a save from the page that loaded the old one is refused
    out.write_text(out.read_text().replace('"ann"', '"carl"'))
    edited = out.read_text()
    stale = api.post("/api/marks", json={**body, "revision": saved.json()["revision"]})
    assert stale.status_code == 409 and "changed since" in stale.json()["error"]
    assert out.read_text() == edited
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # no half files
    lake = copy_lake(study.lake, tmp_path / "lake")
    with lake.writer():
        assert import_marks(out, lake) == 2


def test_a_missing_osm_extract_is_said_in_the_page_data(study, tmp_path):
    api = client(study, tmp_path, osm=tmp_path / "nowhere.osm.pbf")
    page = api.get("/api/marks").json()
    assert page["roads"] == [] and page["tracks"]
    assert any("nowhere.osm.pbf" in p and "not found" in p for p in page["problems"])


def test_the_evaluate_data_follows_the_truth_file(study, tmp_path):
    api = client(study, tmp_path)
    assert api.get("/api/evaluation").json()["n_truth"] == 0
    visit = first_visit(study)
    note = {"visit_id": visit["visit_id"], "annotator": "ann", "signage": "none",
            "maneuver": "straight", "entry_frame": visit["start_frame"] + 2,
            "exit_frame": visit["end_frame"] - 2}
    assert api.post("/api/annotations", json=note).status_code == 200
    result = api.get("/api/evaluation").json()
    assert result["n_truth"] == 1 and result["table1"][0]["n"] == 1
    assert result["worst"][0]["visit_id"] == visit["visit_id"]
    png = api.get("/api/figure10.png")
    assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
