"""`ingest` end to end on simulated drives: truth, idempotence, crashes and bad input."""

from __future__ import annotations

import hashlib
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivelake.ingest.pipeline import ingest
from drivelake.media.encode import H264Writer
from drivelake.sim import overlay
from drivelake.warehouse import Lake, connect

TABLES = ("drives", "frames", "waypoints")


def _digests(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for table in TABLES for p in sorted((root / table).rglob("*.parquet"))}


def _truth(cohort: Path, table: str) -> str:
    return f"'{cohort / 'truth' / f'{table}.parquet'}'"


def _run(src: Path, lake_root: Path) -> tuple[int, str, str]:
    proc = subprocess.run([sys.executable, "-m", "drivelake.cli", "ingest", str(src), "--lake",
                           str(lake_root), "--quiet"], capture_output=True, text=True)
    return proc.returncode, proc.stdout, proc.stderr


def test_drive_ids_and_clock_match_truth(ingested, cohort):
    con = connect(ingested)
    truth = con.execute(f"SELECT drive_id FROM {_truth(cohort, 'drives')} ORDER BY 1").fetchall()
    assert con.execute("SELECT drive_id FROM drives ORDER BY 1").fetchall() == truth
    err_s, n = con.execute(f"""
        SELECT max(abs(epoch(f.ts_utc) - epoch(t.ts_utc))), count(*)
        FROM frames f JOIN {_truth(cohort, 'frames')} t USING (drive_id, camera, frame)
        """).fetchone()
    assert n == 2 * 2 * 180 and err_s < 0.5 / 30  # frame-accurate: within half a frame


def test_overlay_time_and_speed_read_back_exactly(ingested, cohort):
    con = connect(ingested)
    same_time, same_speed, n = con.execute(f"""
        SELECT sum((f.overlay_time = t.shown_time)::INT),
               sum((abs(f.speed_mps - t.shown_speed_mps) < 1e-3)::INT), count(*)
        FROM frames f JOIN {_truth(cohort, 'frames')} t USING (drive_id, camera, frame)
        """).fetchone()
    assert same_time == n and same_speed == n
    # each reading carries the recogniser's confidence; these clean overlays are all sure
    lowest = con.execute("SELECT min(time_conf), min(speed_conf), count(time_conf), "
                         "count(speed_conf) FROM frames").fetchone()
    assert lowest[0] >= 0.6 and lowest[1] >= 0.6 and lowest[2] == lowest[3] == n


def test_distance_follows_the_true_odometer_delayed_by_the_overlays_lag(ingested, cohort):
    """The profile does not give the overlay's lag (no user knows it), so the lake's odometer
    is the true one as the overlay saw it: `speed_lag_s` late, and integrated right."""
    con = connect(ingested)
    lags = dict(con.execute(f"SELECT drive_id, speed_lag_s FROM {_truth(cohort, 'drives')}")
                .fetchall())
    for drive_id, lag_s in lags.items():
        rows = con.execute(f"""
            SELECT f.dist_m, t.odometer_m, epoch(t.ts_utc) AS t_s
            FROM frames f JOIN {_truth(cohort, 'frames')} t USING (drive_id, camera, frame)
            WHERE f.drive_id = ? AND f.camera = 'scene' ORDER BY f.frame
            """, [drive_id]).fetchnumpy()
        t_s = rows["t_s"] - rows["t_s"][0]
        seen_m = np.interp(t_s - lag_s, t_s, rows["odometer_m"])
        settled = np.flatnonzero(t_s > lag_s + 1.0)  # the overlay shows speeds of the drive
        travelled_m = rows["dist_m"][settled] - rows["dist_m"][settled[0]]
        worst_m = np.abs(travelled_m - (seen_m[settled] - seen_m[settled[0]])).max()
        assert worst_m < 0.02 * rows["odometer_m"].max() + 0.5, drive_id


def test_waypoints_and_drive_metadata(ingested, cohort):
    con = connect(ingested)
    n_truth = con.execute(f"SELECT count(*) FROM {_truth(cohort, 'waypoints')}").fetchone()[0]
    assert con.execute("SELECT count(*) FROM waypoints").fetchone()[0] == n_truth
    row = con.execute("""SELECT scene_codec, scene_frames, cabin_frames, scene_width_px,
                                len(scene_fingerprints), time_zone IS NOT NULL FROM drives
                         WHERE participant_id = 'P01'""").fetchone()
    assert row == ("h264", 180, 180, 640, 1, True)
    status = con.execute("SELECT step, status, count(*) FROM runs GROUP BY ALL ORDER BY 1"
                         ).fetchall()
    assert status == [("derive", "ok", 2), ("ingest", "ok", 2)]


def test_reingest_leaves_byte_identical_tables(ingested, cohort, tmp_path):
    root = tmp_path / "lake"
    shutil.copytree(ingested, root)
    before = _digests(root)
    report = ingest(cohort, Lake(root), progress=False, echo=lambda _l: None, force=True)
    assert len(report.ingested) == 2
    assert _digests(root) == before


def test_reingest_skips_current_drives_and_redoes_changed_ones(ingested, cohort_copy, tmp_path):
    root = tmp_path / "lake"
    shutil.copytree(ingested, root)
    first = ingest(cohort_copy, Lake(root), progress=False, echo=lambda _l: None)
    assert len(first.ingested) == 2  # a new source folder: not current
    again = ingest(cohort_copy, Lake(root), progress=False, echo=lambda _l: None)
    assert (len(again.ingested), len(again.current)) == (0, 2)
    log = cohort_copy / "P02" / "drive_01" / "drive_log.csv"
    log.write_text(log.read_text() + "\n")
    changed = ingest(cohort_copy, Lake(root), progress=False, echo=lambda _l: None)
    assert (len(changed.ingested), len(changed.current)) == (1, 1)
    statuses = connect(root).execute(
        "SELECT status, count(*) FROM runs GROUP BY 1 ORDER BY 1").fetchall()
    assert dict(statuses)["skipped"] == 3


def test_killed_reingest_leaves_previous_state_readable(ingested, cohort, tmp_path):
    root = tmp_path / "lake"
    shutil.copytree(ingested, root)
    before = _digests(root)
    proc = subprocess.Popen([sys.executable, "-m", "drivelake.cli", "ingest", str(cohort),
                             "--lake", str(root), "--quiet", "--force"], stderr=subprocess.DEVNULL)
    time.sleep(3.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert _digests(root) == before  # every file is the old one or the identical new one
    con = connect(root)
    assert con.execute("SELECT count(*) FROM frames").fetchone()[0] == 720
    report = ingest(cohort, Lake(root), progress=False, echo=lambda _l: None, force=True)
    assert len(report.ingested) == 2 and not list(root.rglob("*.tmp"))  # lock released


def test_segmented_recording_is_one_drive_with_continuous_frames(tmp_path):
    from drivelake.sim.cohort import simulate

    src = tmp_path / "src"
    simulate(src, participants=1, drives=1, seed=3, size=(480, 270), duration_s=5.0, segment_s=2.0)
    assert len(list((src / "P01" / "drive_01").glob("scene_*.mp4"))) == 3
    lake = Lake(tmp_path / "lake")
    assert len(ingest(src, lake, progress=False, echo=lambda _l: None).ingested) == 1
    con = connect(lake)
    frames, segments, gaps = con.execute("""
        SELECT count(*), count(DISTINCT segment), max(step_s) FROM (
            SELECT segment, epoch(ts_utc) - epoch(lag(ts_utc) OVER (ORDER BY frame)) AS step_s
            FROM frames WHERE camera = 'scene')""").fetchone()
    assert (frames, segments) == (150, 3) and gaps < 1.5 / 30


# --- bad input: one line naming the file, the other drives still ingest -------------------


def _break(src: Path, how: str) -> Path:
    drive = src / "P01" / "drive_01"
    scene = drive / "scene.mp4"
    if how == "truncated_mp4":
        data = scene.read_bytes()
        scene.write_bytes(data[: len(data) // 3])
        return scene
    if how == "zero_byte":
        scene.write_bytes(b"")
        return scene
    if how == "missing_cabin":
        (drive / "cabin.mp4").unlink()
        return drive
    if how == "junk_log":
        log = drive / "drive_log.csv"
        lines = log.read_text().splitlines()
        lines.insert(2, "%%% corrupted line %%%")
        lines.append("2026-99-99T00:00:00Z,1,2")
        log.write_text("\n".join(lines) + "\n")
        return log
    if how in ("log_years_off", "log_partial"):
        log = drive / "drive_log.csv"
        header, *rows = log.read_text().splitlines()
        if how == "log_partial":  # the logger started half-way through the video
            rows = rows[len(rows) // 2:]
        else:  # the camera clock was 7 years off the logger's
            rows = [row.replace("2026-", "2019-", 1) for row in rows]
        log.write_text("\n".join([header, *rows]) + "\n")
        return log
    if how == "broken_profile":
        profile = src / "P01" / "profile.toml"
        profile.write_text(profile.read_text().replace("clock_box_px", "clock_box"))
        return profile
    raise ValueError(how)


@pytest.mark.parametrize("how, fatal, expect", [
    ("truncated_mp4", None, None),  # decided below: either fails or keeps the readable frames
    ("zero_byte", True, "empty file (0 bytes)"),
    ("missing_cabin", False, "no cabin video"),
    ("junk_log", False, "2 line(s) rejected: line 3 ("),
    ("log_years_off", True, "the drive log does not overlap the video (log 2019-"),
    ("log_partial", False, "% of the video"),
    ("broken_profile", True, "[scene.overlay"),
])
def test_bad_input_is_one_line_naming_the_file_and_others_still_ingest(cohort_copy, tmp_path,
                                                                       how, fatal, expect):
    broken = _break(cohort_copy, how)
    code, _, err = _run(cohort_copy, tmp_path / "lake")
    lines = [line for line in err.splitlines() if str(broken) in line]
    assert lines, err
    assert all(line.startswith(("error: ", "warning: ")) for line in lines)
    if expect:
        assert any(expect in line for line in lines), lines
    con = connect(tmp_path / "lake")
    ingested = {r[0] for r in con.execute("SELECT participant_id FROM drives").fetchall()}
    assert "P02" in ingested
    failed = "P01" not in ingested
    assert code == (1 if failed else 0)  # a drive that failed fails the command; the rest land
    if fatal is True:
        assert failed and any(line.startswith("error: ") for line in lines)
    if fatal is False:
        assert not failed


def test_truncated_video_keeps_what_decodes_and_says_so(cohort_copy, tmp_path):
    scene = _break(cohort_copy, "truncated_mp4")
    code, _, err = _run(cohort_copy, tmp_path / "lake")
    assert str(scene) in err
    con = connect(tmp_path / "lake")
    rows = con.execute("SELECT scene_frames FROM drives WHERE participant_id = 'P01'").fetchall()
    assert rows == [] or rows[0][0] < 180  # either refused or only the decodable frames
    assert code == (1 if rows == [] else 0)


def test_nothing_ingestable_exits_non_zero(tmp_path):
    src = tmp_path / "src" / "P01"
    (src / "d1").mkdir(parents=True)
    (src / "profile.toml").write_text("this is not toml [")
    (src / "d1" / "scene.mp4").write_bytes(b"")
    code, _, err = _run(tmp_path / "src", tmp_path / "lake")
    assert code == 1 and "profile.toml: not valid TOML" in err


def _overlay_video(path: Path, n: int, blank: range) -> None:
    style = overlay.OverlayStyle()
    lay = overlay.layout(480, 270, style)
    import datetime as dt

    start = dt.datetime(2026, 5, 4, 9, 0, 0, 400000)
    rng = np.random.default_rng(0)
    background = np.clip(rng.normal(90, 20, (270, 480, 3)), 0, 255)
    with H264Writer(path, 30, 480, 270) as writer:
        for k in range(n):
            noisy = background + rng.normal(0, 3, background.shape)
            frame = np.clip(noisy, 0, 255).astype(np.uint8)
            wall = (start + dt.timedelta(seconds=k / 30)).replace(microsecond=0)
            if k not in blank:
                overlay.draw(frame, lay, wall, 10.0)
            writer.write(frame)
    return lay


def test_a_time_only_overlay_takes_its_date_from_start_utc(tmp_path):
    """The clock box holds the time of day and no date (as on many action cameras); the date
    comes from the drive folder's start_utc.txt, the seconds from the overlay's ticks."""
    drive = tmp_path / "src" / "P01" / "d1"
    drive.mkdir(parents=True)
    lay = _overlay_video(drive / "scene.mp4", 90, range(0))
    box = "[" + ", ".join(map(str, lay.clock_box_px)) + "]"
    (tmp_path / "src" / "P01" / "profile.toml").write_text(f"""time_zone = "Europe/Paris"
[scene]
size_px = [480, 270]
[scene.overlay]
clock_box_px = {box}
""")
    (drive / "start_utc.txt").write_text("2026-05-04T06:59:58Z\n")  # 2 s early, 08:59:58 local
    code, _, err = _run(tmp_path / "src", tmp_path / "lake")
    assert code == 0, err
    con = connect(tmp_path / "lake")
    start, evidence = con.execute("SELECT start_utc, clock_evidence FROM drives").fetchone()
    # the overlay shows 09:00:00 local from 0.4 s into its first second
    assert start.isoformat().startswith("2026-05-04T07:00:00")
    assert "no date: 2026-05-04 from start_utc" in evidence


def test_unreadable_overlay_stretch_is_flagged_and_the_clock_bridges_it(tmp_path):
    drive = tmp_path / "src" / "P01" / "d1"
    drive.mkdir(parents=True)
    lay = _overlay_video(drive / "scene.mp4", 150, range(40, 100))

    def box(b):
        return "[" + ", ".join(map(str, b)) + "]"

    (tmp_path / "src" / "P01" / "profile.toml").write_text(f"""time_zone = "UTC"
[scene]
size_px = [480, 270]
[scene.overlay]
clock_box_px = {box(lay.clock_box_px)}
speed_box_px = {box(lay.speed_box_px)}
""")
    code, _, err = _run(tmp_path / "src", tmp_path / "lake")  # the date box is missing
    assert code == 1 and "shows a time but no date: add [scene.overlay] date_box_px" in err
    profile = tmp_path / "src" / "P01" / "profile.toml"
    profile.write_text(profile.read_text() + f"date_box_px = {box(lay.date_box_px)}\n")
    code, _, err = _run(tmp_path / "src", tmp_path / "lake")
    assert code == 0 and "overlay time unreadable on 60/150 frames" in err
    con = connect(tmp_path / "lake")
    flags = con.execute("SELECT time_flag, count(*) FROM frames GROUP BY 1 ORDER BY 1").fetchall()
    assert flags == [("ok", 90), ("unreadable", 60)]
    steps = np.diff([r[0] for r in con.execute(
        "SELECT epoch(ts_utc) FROM frames ORDER BY frame").fetchall()])
    assert np.allclose(steps, 1 / 30, atol=1e-4)
    assert con.execute("SELECT count(*) FROM frames WHERE speed_mps IS NULL").fetchone()[0] == 60


def test_lake_locked_by_another_writer_is_a_clear_error(cohort, tmp_path):
    lake = Lake(tmp_path / "lake")
    with lake.writer():
        proc = subprocess.run([sys.executable, "-c",
                               "import sys; from drivelake.cli import main; "
                               "import drivelake.warehouse.lake as l; l.LOCK_WAIT_S = 0.2; "
                               f"sys.exit(main(['ingest', '{cohort}', '--lake', '{lake.root}', "
                               f"'--quiet']))"],
                              capture_output=True, text=True)
    assert proc.returncode == 1 and "lake is being written by pid" in proc.stderr
