"""The annotate page's data: a blind sample of visits, their frames, and the truth file.

The page is blind: the visit list and a visit's clip carry ids and frame numbers only; the
estimated signage, manoeuvre and bounds come back only in the answer to a save. Saved rows go to
`<truth>/visits.csv` in `drivelake evaluate`'s format (one row per visit, `visit_id` naming the
visit the annotator saw, with `annotator` and `annotated_at`); skipped visits, with the reason,
to `<truth>/skipped.csv`. Each save rewrites the file atomically under a lock, keeping every
other row, so two annotators on different visits never lose each other's work; a save over a
visit someone else saved since the page opened it is refused.
"""

from __future__ import annotations

import csv
import io
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final

import cv2
import duckdb
import numpy as np
import polars as pl

from drivelake.evaluation.truth import MANEUVERS, SIGNAGE
from drivelake.media.video import VideoError, iter_window
from drivelake.review.files import LOCK, write_atomic
from drivelake.warehouse import Lake, connect, records

TRUTH_COLUMNS: Final = ("visit_id", "drive_id", "mark_id", "signage", "maneuver", "entry_frame",
                        "exit_frame", "annotator", "annotated_at")
SKIP_COLUMNS: Final = ("visit_id", "drive_id", "mark_id", "reason", "annotator", "annotated_at")
FRAME_WIDTH_PX: Final = 800  # frames are scaled to at most this width for the page
REVEALED: Final = ("signage", "maneuver", "entry_frame", "exit_frame", "entry_rule", "exit_rule")


class AnnotationError(ValueError):
    """An annotation that cannot be saved; the message says why (nothing was written)."""


class Conflict(AnnotationError):
    """Someone else saved this visit since the page opened it."""


def sample_visits(lake: Lake, where: str | None, per_signage: int | None,
                  seed: int) -> list[dict[str, Any]]:
    """Visits with a window matching `where` (SQL over visit_summary's columns), `per_signage`
    at random from each estimated signage (all where None). Ids only: the page is blind."""
    con = connect(lake)
    try:
        frame = con.sql(f"""SELECT s.visit_id, s.drive_id, s.mark_id, s.signage
                            FROM visit_summary s JOIN visits v USING (visit_id)
                            WHERE v.start_frame IS NOT NULL AND ({where or 'true'})
                            ORDER BY s.visit_id""").pl()
    except duckdb.Error as exc:  # parser and binder errors: the filter is the user's
        raise AnnotationError(f"filter {where!r}: {str(exc).splitlines()[0]}") from None
    if per_signage is not None:
        frame = (frame.with_columns(pl.int_range(pl.len()).shuffle(seed).over("signage")
                                    .alias("draw"))
                 .filter(pl.col("draw") < per_signage).drop("draw").sort("visit_id"))
    return frame.drop("signage").to_dicts()


def visit_clip(lake: Lake, visit_id: str) -> dict[str, Any]:
    """The visit's scene frames and, for each, the cabin frame nearest in drive time."""
    con = connect(lake)
    rows = records(con, """SELECT v.visit_id, v.drive_id, v.mark_id, v.start_frame, v.end_frame,
                                  d.scene_fps FROM visits v JOIN drives d USING (drive_id)
                           WHERE v.visit_id = ?""", [visit_id])
    if not rows:
        raise LookupError(f"visit {visit_id!r} is no longer in the lake (re-ingested or its "
                          f"mark removed?)")
    visit = rows[0]
    if visit["start_frame"] is None:
        raise LookupError(f"visit {visit_id!r} has no window to show")
    cabin = con.execute("""
        WITH s AS (SELECT frame, ts_utc FROM frames WHERE drive_id = $d AND camera = 'scene'
                   AND frame BETWEEN $a AND $b),
             c AS (SELECT frame, ts_utc FROM frames WHERE drive_id = $d AND camera = 'cabin')
        SELECT s.frame, c.frame FROM s ASOF LEFT JOIN c ON c.ts_utc >= s.ts_utc
        ORDER BY s.frame""", {"d": visit["drive_id"], "a": visit["start_frame"],
                              "b": visit["end_frame"]}).fetchall()
    return {**visit, "cabin_frames": [c for _s, c in cabin]}


@dataclass
class _Decoding:
    """One camera's window being decoded in the background, frame by frame, as JPEG."""

    first: int
    last: int
    jpegs: dict[int, bytes]
    done: bool = False
    error: str | None = None


class FrameCache:
    """JPEG frames of the last few windows asked for; decoding runs in a thread and a request
    waits only for the frame it wants."""

    def __init__(self, lake: Lake, keep: int = 4) -> None:
        self.lake, self.keep = lake, keep
        self.windows: OrderedDict[tuple[str, str], _Decoding] = OrderedDict()
        self.ready = threading.Condition()

    def _start(self, drive_id: str, camera: str, first: int, last: int) -> _Decoding:
        con = connect(self.lake)
        [drive] = records(con, f"SELECT {camera}_files AS files FROM drives WHERE drive_id = ?",
                          [drive_id])
        index = con.execute("""SELECT pts_s, segment FROM frames WHERE drive_id = ?
                               AND camera = ? ORDER BY frame""", [drive_id, camera]).fetchnumpy()
        job = _Decoding(first, last, {})

        def decode() -> None:
            try:
                for frame in iter_window(list(drive["files"]), np.asarray(index["pts_s"]),
                                         np.asarray(index["segment"]), first, last):
                    bgr = frame.bgr()
                    if bgr.shape[1] > FRAME_WIDTH_PX:
                        scale = FRAME_WIDTH_PX / bgr.shape[1]
                        bgr = cv2.resize(bgr, (FRAME_WIDTH_PX, round(bgr.shape[0] * scale)),
                                         interpolation=cv2.INTER_AREA)
                    _ok, data = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 85])
                    with self.ready:
                        job.jpegs[frame.index] = data.tobytes()
                        self.ready.notify_all()
            except (VideoError, OSError, ValueError) as exc:
                job.error = str(exc)
            with self.ready:
                job.done = True
                self.ready.notify_all()

        threading.Thread(target=decode, daemon=True).start()
        return job

    def jpeg(self, drive_id: str, camera: str, first: int, last: int, frame: int,
             timeout_s: float = 60.0) -> bytes:
        key = (drive_id, camera, first, last)
        with self.ready:
            job = self.windows.get(key)
        if job is None:  # the lake is read outside the lock: other windows keep serving
            started = self._start(drive_id, camera, first, last)
            with self.ready:
                job = self.windows.setdefault(key, started)
                while len(self.windows) > self.keep:
                    self.windows.popitem(last=False)
        with self.ready:
            if key in self.windows:
                self.windows.move_to_end(key)
            self.ready.wait_for(lambda: frame in job.jpegs or job.done, timeout=timeout_s)
            if frame in job.jpegs:
                return job.jpegs[frame]
        raise LookupError(f"{camera} frame {frame} of {drive_id} could not be decoded"
                          + (f": {job.error}" if job.error else ""))


class ClipCache:
    """`visit_clip` answers for a few seconds, so stepping frames does not query the lake for
    every frame (a re-ingest shows within `ttl_s`)."""

    def __init__(self, lake: Lake, ttl_s: float = 30.0) -> None:
        self.lake, self.ttl_s = lake, ttl_s
        self.clips: dict[str, tuple[float, dict[str, Any]]] = {}

    def get(self, visit_id: str) -> dict[str, Any]:
        now = time.monotonic()
        hit = self.clips.get(visit_id)
        if hit is None or now - hit[0] > self.ttl_s:
            hit = (now, visit_clip(self.lake, visit_id))
            self.clips = {k: v for k, v in self.clips.items() if now - v[0] <= self.ttl_s}
            self.clips[visit_id] = hit
        return hit[1]


def _read_rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _csv(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> bytes:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue().encode()


def annotations(truth: Path) -> dict[str, dict[str, str]]:
    """Saved and skipped visits by id (what the page marks as done)."""
    done = {r["visit_id"]: {**r, "skipped": ""} for r in _read_rows(truth / "visits.csv")}
    done |= {r["visit_id"]: {**r, "skipped": "1"} for r in _read_rows(truth / "skipped.csv")}
    return done


def _validated(lake: Lake, note: dict[str, Any]) -> dict[str, Any]:
    clip = visit_clip(lake, str(note.get("visit_id")))  # LookupError: gone from the lake
    if note.get("skip_reason"):
        return {**clip, "reason": str(note["skip_reason"]).strip()}
    if note.get("signage") not in SIGNAGE:
        raise AnnotationError(f"signage must be one of {', '.join(SIGNAGE)}")
    if note.get("maneuver") not in MANEUVERS:
        raise AnnotationError(f"manoeuvre must be one of {', '.join(MANEUVERS)}")
    try:
        entry, exit_ = int(note["entry_frame"]), int(note["exit_frame"])
    except (KeyError, TypeError, ValueError):
        raise AnnotationError("mark both the entry and the exit frame") from None
    n_frames = connect(lake).execute("SELECT count(*) FROM frames WHERE drive_id = ? AND "
                                     "camera = 'scene'", [clip["drive_id"]]).fetchall()[0][0]
    if not 0 <= entry <= exit_ < n_frames:
        raise AnnotationError(f"entry {entry} must come at or before exit {exit_}, both within "
                              f"the drive's {n_frames} frames")
    return {**clip, "signage": note["signage"], "maneuver": note["maneuver"],
            "entry_frame": entry, "exit_frame": exit_}


def save_annotation(lake: Lake, truth: Path, note: dict[str, Any], annotator: str) -> dict:
    """Save one visit's annotation (or its skip); returns the estimates, now revealed.

    `note["replaces"]` is the `annotated_at` of the row the page showed as saved (None if it
    showed none): if the file holds another, someone else saved this visit since."""
    if not annotator.strip():
        raise AnnotationError("say who you are (the annotator's name) before saving")
    row = _validated(lake, note)
    row |= {"annotator": annotator.strip(),
            "annotated_at": datetime.now(UTC).isoformat(timespec="milliseconds")}
    skipped = "reason" in row
    with LOCK:
        saved = annotations(truth).get(row["visit_id"])
        if (saved or {}).get("annotated_at") != note.get("replaces"):
            raise Conflict(f"visit {row['visit_id']} was saved by {saved['annotator']} at "
                           f"{saved['annotated_at']} since you opened it: reload it")
        for name, columns, keep in (("visits.csv", TRUTH_COLUMNS, not skipped),
                                    ("skipped.csv", SKIP_COLUMNS, skipped)):
            path = truth / name
            before = _read_rows(path)
            rows = [r for r in before if r["visit_id"] != row["visit_id"]]
            if keep or len(rows) != len(before):
                write_atomic(path, _csv([*rows, row] if keep else rows, columns))
    estimate = records(connect(lake), f"SELECT {', '.join(REVEALED)} FROM visit_summary "
                                      "WHERE visit_id = ?", [row["visit_id"]])
    return {"saved": row, "estimate": estimate[0] if estimate else None}
