"""The review pages and the Rerun web viewer in headless Chromium, with every request to another
host blocked: a test fails if a page tries one. Screenshots go to test-artifacts/browser/."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from drivelake.evaluation import evaluate
from drivelake.explorer.view import rerun_cli
from drivelake.explorer.webviewer import viewer_assets
from drivelake.review.app import ReviewConfig, create_app
from drivelake.warehouse import connect
from tests.review import browser
from tests.review.conftest import copy_lake, free_port, served


@pytest.fixture(scope="module")
def app_url(study, tmp_path_factory):
    browser.chromium()
    folder = tmp_path_factory.mktemp("review_out")
    config = ReviewConfig(lake=study.lake, truth=folder / "truth",
                          marks_out=folder / "marks.geojson", osm=study.src / "map.osm",
                          proposed=study.proposed, reviewer="",
                          viewer_assets=viewer_assets(rerun_cli()))
    with served(create_app(config)) as url:
        yield url, config


def test_the_marks_page_accepts_moves_adds_and_the_file_imports(app_url, study, tmp_path):
    from drivelake.ingest.marks import import_marks, read_marks

    url, config = app_url
    proposed = json.loads(study.proposed.read_text())["features"]
    keep, move = (f["properties"]["mark_id"] for f in proposed)
    with browser.page() as (tab, outside):
        tab.goto(f"{url}/static/marks.html")
        tab.wait_for_selector("body[data-ready='1']")
        assert tab.locator("path.leaflet-interactive").count() >= 2  # roads and the track
        tab.fill("#reviewer", "tester")
        tab.locator(f"[data-mark-id='{keep}']").click()
        tab.click("#detail .accept")
        pin = tab.locator(f"[data-mark-id='{move}']").bounding_box()
        x, y = pin["x"] + pin["width"] / 2, pin["y"] + pin["height"] / 2
        tab.mouse.move(x, y)
        tab.mouse.down()
        tab.mouse.move(x + 20, y + 10, steps=5)
        tab.mouse.move(x + 40, y + 30, steps=5)
        tab.mouse.up()
        tab.on("dialog", lambda dialog: dialog.accept("the corner shop"))  # the new mark's label
        tab.click("#add")
        box = tab.locator("#map").bounding_box()
        tab.mouse.click(box["x"] + 60, box["y"] + box["height"] - 60)
        tab.wait_for_selector("[data-mark-id='added_1']")
        tab.click("#save")
        tab.wait_for_selector("#saved")
        browser.screenshot(tab, "marks_page")
        marks = {m["mark_id"]: m for m in read_marks(config.marks_out)}
        assert set(marks) == {keep, move, "added_1"}
        assert marks["added_1"]["label"] == "the corner shop"
        before = {f["properties"]["mark_id"]: f["geometry"]["coordinates"] for f in proposed}
        assert marks[keep]["lon_deg"] == pytest.approx(before[keep][0], abs=1e-9)
        assert abs(marks[move]["lon_deg"] - before[move][0]) > 1e-6  # dragged east
        assert marks[move]["lat_deg"] < before[move][1]  # and south
        doc = json.loads(config.marks_out.read_text())
        assert sorted(f["properties"]["decision"] for f in doc["features"]) == [
            "accepted", "added", "moved"]
        assert {f["properties"]["reviewed_by"] for f in doc["features"]} == {"tester"}
        # someone else saves meanwhile: this page's next save is refused and says so
        config.marks_out.write_text(config.marks_out.read_text().replace("tester", "other"))
        edited = config.marks_out.read_text()
        tab.click("#save")
        tab.wait_for_selector("#save-error")
        assert "changed since" in tab.inner_text("#save-error")
        assert config.marks_out.read_text() == edited
        assert outside == []
    lake = copy_lake(study.lake, tmp_path / "lake")
    with lake.writer():
        assert import_marks(config.marks_out, lake) == 3


def _truth_row(study, visit_id: str) -> dict:
    import pyarrow.parquet as pq

    [visit] = connect(study.lake).execute(
        "SELECT drive_id, mark_id FROM visits WHERE visit_id = ?", [visit_id]).fetchall()
    rows = pq.read_table(study.src / "truth" / "visits.parquet").to_pylist()
    return next(r for r in rows if r["mark_id"] == visit[1])


def _walk_to(tab, target: int) -> None:
    """Step with the keys only: Shift+→ by tens, then → or ← by ones."""
    now = int(tab.get_attribute("#frameno", "data-frame"))
    while target - now >= 10:
        tab.keyboard.press("Shift+ArrowRight")
        now += 10
    while now != target:
        tab.keyboard.press("ArrowRight" if target > now else "ArrowLeft")
        now += 1 if target > now else -1
    tab.wait_for_function(f"document.getElementById('frameno').dataset.frame == '{target}'")


def test_the_annotate_page_marks_a_visit_blind_and_the_truth_evaluates(app_url, study):
    url, config = app_url
    with browser.page() as (tab, outside):
        answers = []
        tab.on("response", lambda r: answers.append(r.url) if "/api/" in r.url else None)
        tab.goto(f"{url}/static/annotate.html")
        tab.fill("#reviewer", "tester")
        tab.click("#load")
        tab.wait_for_selector("#visits button")
        visit_id = tab.get_attribute("#visits button >> nth=0", "data-visit-id")
        tab.click("#visits button >> nth=0")
        tab.wait_for_selector("#frameno[data-frame]")
        truth = _truth_row(study, visit_id)
        tab.click("body")  # keys go to the page, not an input
        start = int(tab.get_attribute("#frameno", "data-frame"))
        tab.keyboard.press("Shift+ArrowRight")
        tab.keyboard.press("ArrowRight")
        tab.wait_for_function(
            f"document.getElementById('frameno').dataset.frame == '{start + 11}'")
        tab.keyboard.press("Shift+ArrowLeft")
        tab.keyboard.press("ArrowLeft")
        tab.wait_for_function(f"document.getElementById('frameno').dataset.frame == '{start}'")
        _walk_to(tab, truth["entry_frame"])
        tab.keyboard.press("e")
        _walk_to(tab, truth["exit_frame"])
        tab.keyboard.press("x")
        tab.wait_for_function("document.getElementById('scene').complete && "
                              "document.getElementById('scene').naturalWidth > 0")
        assert tab.inner_text("#reveal") == ""  # blind until saved
        tab.select_option("#signage", truth["signage"])
        tab.select_option("#maneuver", truth["maneuver"])
        browser.screenshot(tab, "annotate_page")
        tab.click("#save")
        tab.wait_for_selector("#reveal #saved")
        assert "estimated" in tab.inner_text("#reveal")
        browser.screenshot(tab, "annotate_page_saved")
        assert not [u for u in answers if "evaluation" in u]
        # an annotation for a visit that is no longer in the lake: said in the page
        tab.evaluate("view.clip.visit_id = 'P09_gone_1'; view.clip.saved = null")
        tab.click("#save")
        tab.wait_for_selector("#save-error")
        assert "no longer in the lake" in tab.inner_text("#save-error")
        tab.goto(f"{url}/static/evaluate.html")
        tab.wait_for_selector("body[data-ready='1']")
        tab.wait_for_function("document.getElementById('figure10').naturalWidth > 0")
        assert tab.locator("#worst a").count() == 1
        browser.screenshot(tab, "evaluate_page")
        assert outside == []
    saved = (config.truth / "visits.csv").read_text().splitlines()
    assert len(saved) == 2 and saved[1].startswith(visit_id)
    report, pairs = evaluate(study.lake, config.truth)
    assert report["n_truth"] == 1 and report["n_matched"] == 1
    assert pairs[0].estimate.visit_id == visit_id
    # the same visit against the simulator's own truth row: the same bounds, to within the
    # frame (the simulator's truth gives exact times, the page the frame's clock)
    reference = {p.truth.mark_id: p for p in evaluate(study.lake, study.src / "truth")[1]}
    mine, sims = pairs[0], reference[truth["mark_id"]]
    [fps] = connect(study.lake).execute("SELECT scene_fps FROM drives").fetchall()[0]
    assert mine.truth.entry_s == pytest.approx(sims.truth.entry_s, abs=1 / fps)
    assert mine.truth.exit_s == pytest.approx(sims.truth.exit_s, abs=1 / fps)
    assert (mine.truth.signage, mine.truth.maneuver) == (sims.truth.signage, sims.truth.maneuver)


def _drawn(shot: np.ndarray, box: tuple[float, float, float, float]) -> bool:
    """A region holds a drawing: many distinct colours, not a flat panel."""
    h, w = shot.shape[:2]
    x0, y0, x1, y1 = (int(box[0] * w), int(box[1] * h), int(box[2] * w), int(box[3] * h))
    region = shot[y0:y1, x0:x1].reshape(-1, 3)
    return len(np.unique(region // 8, axis=0)) > 40 and float(region.std()) > 12


def test_the_rerun_web_viewer_draws_a_visit_and_fetches_nothing_from_outside(study):
    import cv2

    visit_id = connect(study.lake).execute(
        "SELECT visit_id FROM visits WHERE start_frame IS NOT NULL ORDER BY 1").fetchall()[0][0]
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "drivelake.cli", "view", visit_id, "--lake",
                             str(study.lake.root), "--serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        while line and "serving" not in line:
            line = proc.stdout.readline()
        assert "127.0.0.1" in line, line
        with browser.page(1600, 1000) as (tab, outside):
            for _ in range(60):
                try:
                    tab.goto(f"http://127.0.0.1:{port}/")
                    break
                except Exception:  # the server may still be binding
                    time.sleep(0.5)
            regions = {"scene video": (0.01, 0.07, 0.36, 0.36),
                       "cabin video": (0.39, 0.07, 0.74, 0.36),
                       "plots": (0.01, 0.40, 0.74, 0.82), "map": (0.76, 0.06, 0.99, 0.29)}
            deadline, shot = time.monotonic() + 120, None
            while time.monotonic() < deadline:
                time.sleep(3)
                path = browser.screenshot(tab, "rerun_web_viewer")
                shot = cv2.imread(str(path))
                missing = [k for k, box in regions.items() if not _drawn(shot, box)]
                if not missing:
                    break
            assert not missing, f"not drawn after 120 s: {missing} (see {path})"
            refused = tab.evaluate("window.drivelakeRefused")
            assert outside == [], outside
        print(f"refused in the page (rerun's own update check and analytics): {refused}")
    finally:
        proc.kill()
        proc.wait()


def test_review_listens_on_localhost_only(study, tmp_path):
    import urllib.request

    import psutil

    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "drivelake.cli", "review", "--lake",
                             str(study.lake.root), "--port", str(port), "--osm",
                             str(tmp_path / "missing.osm"), "--truth", str(tmp_path / "t")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/api/settings", timeout=2)
                break
            except OSError:
                assert time.monotonic() < deadline, "drivelake review did not come up"
                time.sleep(0.3)
        family = psutil.Process(proc.pid)
        listening = [c.laddr for p in [family, *family.children(recursive=True)]
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and all(a.ip == "127.0.0.1" for a in listening), listening
        with browser.page() as (tab, outside):  # the missing extract, said in the page
            tab.goto(f"http://127.0.0.1:{port}/static/marks.html")
            tab.wait_for_selector("body[data-ready='1']")
            assert "missing.osm: OSM extract not found" in tab.inner_text("#messages")
            assert tab.locator("path.leaflet-interactive").count() >= 1  # the track still
            assert outside == []
    finally:
        proc.terminate()
        _out, err = proc.communicate(timeout=20)
    assert "missing.osm: file not found" in err  # the missing extract, said on the command line
