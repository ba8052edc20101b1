"""Per-drive derived tables: the SQL layers computed once per drive, kept as Parquet.

Whatever the views compute per drive (visits, halts, evidence, bounds, scans, the visit
summary, traffic density) is computed by `refresh()` with DuckDB from the same `sql/*.sql`
files, one drive at a time, and written under `<lake>/derived/<view>/participant_id=…/
drive_date=…/<drive_id>.parquet`. Each view's stamp hashes what it reads, followed through
the views and macros it names: their SQL, the parameters they name, the drive's files of the
tables they read (size and modification time), the marks files and the drive's last
processor runs. A view is rewritten only where its stamp changed, and each drive's stamps are
kept in `<lake>/derived/_stamps/<drive_id>.json`, written after its files.

After the drives, each view's files are compacted into one file per participant
(`derived/_compact/<view>/<participant_id>.parquet`, sorted so that a filter on one visit reads
one row group), and a manifest (`derived/_manifest.json`) records the SQL and parameters they
were computed with. Every write into a table removes the manifest (`Lake`), so `connect()`
trusts the compacted files by reading one small file; without a manifest it checks every
drive's stamps and reads the per-drive files, and where those are stale it computes the views
live and says so.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cache
from multiprocessing import get_context
from pathlib import Path
from typing import Final

import duckdb

from drivelake.warehouse.lake import Lake, has_data_file, write_bytes_atomic
from drivelake.warehouse.params import Param, load_params, params_file
from drivelake.warehouse.runs import RunLog, params_hash
from drivelake.warehouse.schemas import TABLES

DERIVED_DIR: Final = "derived"
STAMPS_DIR: Final = "_stamps"
COMPACT_DIR: Final = "_compact"
MANIFEST_VERSION: Final = 1
# an empty file with a table's (or view's) columns, left by a catalog export so that its
# globs always match; in a partition of its own where the table has partitions
SCHEMA_FILE: Final = "_schema.parquet"
SCHEMA_PARTITION: Final = ("participant_id=_schema", "drive_date=1970-01-01")
# the per-drive views, in dependency order; frame-level views (odometer, positions) stay live.
# The per-drive intermediates are kept too: a connection then binds them from one small file
# per participant instead of the per-drive tables' thousands of files.
DERIVED_VIEWS: Final = (
    "stg_fixes", "int_track", "int_mark_segments", "int_passes", "visits",
    "int_processor_missing", "int_ok_visits", "halts", "visit_stopline", "int_visit_turn",
    "int_sign_window", "int_sign_detections", "int_light_followed", "int_stop_sign_track",
    "visit_signage", "visit_maneuver",
    "int_light_pass", "int_light_density", "int_light_arrays", "int_halt_release",
    "int_evidence_missing", "bounds", "head_scans", "visit_scans", "int_visit_zones",
    "int_zone_pose", "visit_scan_metrics", "int_visit_tracks",
    "int_visit_entry_objects", "visit_summary", "traffic_density")
# tables of one file per batch that per-drive views read whole
LAKE_WIDE: Final = tuple(n for n, t in TABLES.items() if not t.per_drive and n != "runs")
_OBJECT = re.compile(r"CREATE OR REPLACE (?:VIEW|MACRO) (\w+)")
_PARAM = re.compile(r"param\('(\w+)'\)")


@dataclass(frozen=True)
class DriveKey:
    participant_id: str
    drive_date: str  # ISO date, as in the partition path
    drive_id: str


@dataclass(frozen=True)
class SqlObject:
    """One view or macro of the SQL files: its text, the names it reads and its parameters."""

    name: str
    text: str
    reads: frozenset[str]
    params: frozenset[str]


def sql_statements(text: str) -> Iterator[str]:
    """The statements of a SQL file, comments removed (the files hold no ';' in strings)."""
    bare = re.sub(r"--[^\n]*", "", text)
    yield from (s.strip() for s in bare.split(";") if s.strip())


def statement_view(statement: str) -> str | None:
    """The view or macro a statement defines."""
    match = _OBJECT.match(statement)
    return match.group(1) if match else None


def schema_path(folder: Path, per_drive: bool) -> Path:
    return folder.joinpath(*SCHEMA_PARTITION, SCHEMA_FILE) if per_drive else folder / SCHEMA_FILE


def derived_scan_glob(lake: Lake, view: str, persistent: bool = False) -> str | None:
    """The glob of a derived view's files; None where it has none (nor, `persistent`, a
    schema file)."""
    folder = derived_dir(lake) / view
    if has_data_file(folder, "*/*/*.parquet") or (
            persistent and schema_path(folder, True).exists()):
        return derived_glob(lake, view)
    return None


@cache
def sql_objects() -> dict[str, SqlObject]:
    """Every view and macro the SQL files define, with what each names directly."""
    from drivelake.warehouse.connect import sql_files

    bodies = {}
    for _, text in sql_files():
        for statement in sql_statements(text):
            if name := statement_view(statement):
                bodies[name] = statement
    known = set(bodies) | set(TABLES)
    return {name: SqlObject(name, body,
                            frozenset(n for n in known - {name}
                                      if re.search(rf"\b{n}\b", body)),
                            frozenset(_PARAM.findall(body)))
            for name, body in bodies.items()}


@cache
def closure(name: str) -> frozenset[str]:
    """The views, macros and tables `name` reads, directly or through others."""
    objects = sql_objects()
    seen: set[str] = set()
    todo = [name]
    while todo:
        current = todo.pop()
        for dep in objects[current].reads if current in objects else ():
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return frozenset(seen)


def derived_dir(lake: Lake) -> Path:
    return lake.root / DERIVED_DIR


def derived_path(lake: Lake, view: str, drive: DriveKey) -> Path:
    return (derived_dir(lake) / view / f"participant_id={drive.participant_id}"
            / f"drive_date={drive.drive_date}" / f"{drive.drive_id}.parquet")


def derived_glob(lake: Lake, view: str) -> str:
    return str(derived_dir(lake) / view / "*" / "*" / "*.parquet")


def compact_path(lake: Lake, view: str, participant_id: str) -> Path:
    return derived_dir(lake) / COMPACT_DIR / view / f"{participant_id}.parquet"


def compact_glob(lake: Lake, view: str) -> str:
    return str(derived_dir(lake) / COMPACT_DIR / view / "*.parquet")


def sql_hash() -> str:
    """The hash of the SQL files (a new release invalidates the manifest); their text, not
    `sql_objects`, which parses every name and would cost a connection 0.1 s."""
    from drivelake.warehouse.connect import sql_files

    return params_hash(dict(sql_files()))


def read_manifest(lake: Lake) -> dict | None:
    try:
        return json.loads(lake.manifest_path().read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def manifest_current(lake: Lake, params: list[Param]) -> bool:
    """Whether the compacted files stand for every drive under these parameters: refresh
    wrote the manifest, no table was written since, and the SQL and parameters are these."""
    manifest = read_manifest(lake)
    return (manifest is not None and manifest.get("version") == MANIFEST_VERSION
            and manifest.get("sql") == sql_hash()
            and manifest.get("params") == {p.name: p.value for p in params}
            and bool(manifest.get("participants")))


def compact(lake: Lake, participants: set[str], echo: Callable[[str], None] = print) -> None:
    """Rewrite each derived view's file of the named participants from their drives' files
    (sorted by every column, participant, drive and visit first; a participant without drive
    files loses its file)."""
    con = duckdb.connect()
    try:
        for view in DERIVED_VIEWS:
            for pid in sorted(participants):
                target = compact_path(lake, view, pid)
                folder = derived_dir(lake) / view / f"participant_id={pid}"
                files = sorted(folder.glob("*/*.parquet"))
                if not files:
                    target.unlink(missing_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                tmp = target.with_name(f".{target.name}.tmp")
                listed = ", ".join("'" + str(f).replace("'", "''") + "'" for f in files)
                con.execute(f"COPY (SELECT * FROM read_parquet([{listed}], hive_partitioning = "
                            f"false) ORDER BY ALL) TO '{tmp}' (FORMAT parquet, COMPRESSION "
                            f"zstd, ROW_GROUP_SIZE 20000)")
                os.replace(tmp, target)
    finally:
        con.close()
    if participants:
        echo(f"compacted the derived tables of {len(participants)} participant(s)")


def write_manifest(lake: Lake, params: list[Param], participants: set[str]) -> None:
    write_bytes_atomic(lake.manifest_path(), json.dumps({
        "version": MANIFEST_VERSION, "sql": sql_hash(),
        "params": {p.name: p.value for p in params},
        "participants": sorted(participants)}, sort_keys=True, indent=1).encode())


def _stamps_path(lake: Lake, drive_id: str) -> Path:
    return derived_dir(lake) / STAMPS_DIR / f"{drive_id}.json"


def lake_drives(lake: Lake) -> list[DriveKey]:
    """The drives of the lake, from the `drives` table's partition paths (no file is read)."""
    out = []
    for path in lake.files("drives"):
        pid = path.parent.parent.name.split("=", 1)[1]
        day = path.parent.name.split("=", 1)[1]
        out.append(DriveKey(pid, day, path.stem))
    return out


def _file_sig(path: str) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_size, st.st_mtime_ns


@dataclass(frozen=True)
class StampInputs:
    """What the stamps of every drive are made of, read once."""

    params: dict[str, float]
    # the files of each lake-wide table (marks, participants, privacy_zones): name, signature
    batches: dict[str, tuple[tuple[str, tuple[int, int] | None], ...]]
    runs: dict[str, dict[str, str]]  # drive_id -> step -> last status

    @classmethod
    def read(cls, lake: Lake, params: list[Param]) -> StampInputs:
        batches = {name: tuple((p.name, _file_sig(str(p))) for p in lake.files(name))
                   for name in LAKE_WIDE}
        runs: dict[str, dict[str, str]] = {}
        files = lake.files("runs")
        if files:
            con = duckdb.connect()
            rows = con.execute(
                "SELECT drive_id, step, arg_max(status, started_utc) FROM read_parquet(?) "
                "WHERE drive_id IS NOT NULL AND step NOT IN ('ingest', 'derive') GROUP BY ALL",
                [[str(f) for f in files]]).fetchall()
            for drive_id, step, status in rows:
                runs.setdefault(drive_id, {})[step] = status
        return cls({p.name: p.value for p in params}, batches, runs)


@cache
def _view_inputs(view: str) -> tuple[str, tuple[str, ...], tuple[str, ...], tuple[str, ...],
                                      bool]:
    """What a view's stamp is made of, beyond the drive: the hash of its SQL and of what it
    reads, the parameters, per-drive and lake-wide tables it reads, and whether it reads runs."""
    objects = sql_objects()
    names = closure(view) | {view}
    sql = params_hash({n: objects[n].text for n in sorted(names & set(objects))})
    params = tuple(sorted({p for n in names & set(objects) for p in objects[n].params}))
    tables = tuple(sorted(t for t in names if t in TABLES and TABLES[t].per_drive))
    return sql, params, tables, tuple(sorted(names & set(LAKE_WIDE))), "runs" in names


def view_stamps(lake: Lake, drive: DriveKey, inputs: StampInputs) -> dict[str, str]:
    """Each derived view's stamp for one drive."""
    sigs = {t: _file_sig(lake.drive_file(t, drive.participant_id, drive.drive_date, drive.drive_id))
            for t, spec in TABLES.items() if spec.per_drive}
    runs = repr(sorted(inputs.runs.get(drive.drive_id, {}).items()))
    out = {}
    for view in DERIVED_VIEWS:
        sql, params, tables, lake_wide, reads_runs = _view_inputs(view)
        parts = [sql, repr([inputs.params[p] for p in params]), repr([sigs[t] for t in tables]),
                 repr([inputs.batches[t] for t in lake_wide]), runs if reads_runs else ""]
        out[view] = hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:16]
    return out


def stored_stamps(lake: Lake, drive_id: str) -> dict[str, str]:
    try:
        return json.loads(_stamps_path(lake, drive_id).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def stale_drives(lake: Lake, params: list[Param]) -> list[DriveKey]:
    """The drives whose derived tables do not match their inputs (or are missing)."""
    inputs = StampInputs.read(lake, params)
    return [d for d in lake_drives(lake)
            if stored_stamps(lake, d.drive_id) != view_stamps(lake, d, inputs)]


def _drive_connection(lake: Lake, drive: DriveKey, params: list[Param]):
    """A DuckDB connection whose tables hold one drive (and every mark), all views defined."""
    from drivelake.warehouse.connect import define_views

    con = duckdb.connect()
    con.execute("SET TimeZone = 'UTC'")
    define_views(con, lake, params, live=False, drive=drive)
    return con


def derive_drive(lake: Lake, drive: DriveKey, params: list[Param], views: list[str],
                 staging: Path) -> dict[str, Path]:
    """Compute the drive's views and write the named ones into `staging`."""
    con = _drive_connection(lake, drive, params)
    out = {}
    try:
        for view in views:
            path = staging / view / f"{drive.drive_id}.parquet"
            path.parent.mkdir(parents=True, exist_ok=True)
            con.execute(f"COPY (SELECT * FROM {view}) TO '{path}' "
                        "(FORMAT parquet, COMPRESSION zstd)")
            out[view] = path
    finally:
        con.close()
    return out


def _derive_job(job: tuple[str, DriveKey, list[Param], list[str], str]) -> dict[str, Path]:
    """A worker's side of `refresh`: one drive's views into the staging folder."""
    root, drive, params, views, staging = job
    return derive_drive(Lake(root), drive, params, views, Path(staging))


def refresh(lake: Lake, echo: Callable[[str], None] = print, runs: RunLog | None = None,
            workers: int = 1) -> dict[str, list[str]]:
    """Bring every drive's derived tables up to date; the caller holds the writer lock.

    Returns drive_id -> the views rewritten (drives already current are left out). Derived
    files of drives no longer in the lake are removed. `workers` > 1 computes drives in that
    many spawned processes; this process alone moves their files into place.
    """
    params = load_params(params_file(lake.root))
    inputs = StampInputs.read(lake, params)
    drives = lake_drives(lake)
    runs = runs or RunLog(lake)
    staging = lake.staging_dir()
    todo = []
    for drive in drives:
        wanted = view_stamps(lake, drive, inputs)
        have = stored_stamps(lake, drive.drive_id)
        views = [v for v in DERIVED_VIEWS if have.get(v) != wanted[v]
                 or not derived_path(lake, v, drive).exists()]
        if views:
            todo.append((drive, views, {**have, **wanted}))
    rewritten: dict[str, list[str]] = {}
    jobs = [(str(lake.root), d, params, v, str(staging)) for d, v, _ in todo]
    try:
        if workers > 1 and len(jobs) > 1:
            pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"))
            outcomes = pool.map(_safe_derive, jobs)
        else:
            pool, outcomes = None, map(_safe_derive, jobs)
        t0 = time.perf_counter()
        for (drive, views, stamps), staged in zip(todo, outcomes, strict=True):
            if isinstance(staged, str):
                line = f"{drive.drive_id}: derived tables not computed ({staged})"
                echo(f"error: {line}")
                runs.add(step="derive", status="failed", participant_id=drive.participant_id,
                         drive_id=drive.drive_id, message=line)
                continue
            for view, path in staged.items():
                target = derived_path(lake, view, drive)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(path, target)
            write_bytes_atomic(_stamps_path(lake, drive.drive_id),
                               json.dumps(stamps, sort_keys=True).encode())
            rewritten[drive.drive_id] = views
            runs.add(step="derive", status="ok", participant_id=drive.participant_id,
                     drive_id=drive.drive_id, code_version="derive:1",
                     params=params_hash(inputs.params), duration_s=time.perf_counter() - t0,
                     message=f"rewrote {len(views)} of {len(DERIVED_VIEWS)}: {', '.join(views)}")
            t0 = time.perf_counter()
        if pool is not None:
            pool.shutdown()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    _drop_orphans(lake, {d.drive_id for d in drives})
    participants = {d.participant_id for d in drives}
    manifest = read_manifest(lake) or {}
    touched = {d.participant_id for d in drives if d.drive_id in rewritten}
    touched |= {pid for pid in participants if not all(
        compact_path(lake, v, pid).exists() for v in DERIVED_VIEWS)}
    touched |= set(manifest.get("participants", ())) - participants
    compact(lake, touched, echo)
    if len(rewritten) == len(todo):  # no drive failed: the compacted files stand for the lake
        write_manifest(lake, params, participants)
    return rewritten


def _safe_derive(job) -> dict[str, Path] | str:
    """`_derive_job`, with a SQL failure as its one-line message (the other drives go on)."""
    try:
        return _derive_job(job)
    except (duckdb.Error, RuntimeError) as exc:
        return str(exc).splitlines()[0]


def _drop_orphans(lake: Lake, drive_ids: set[str]) -> None:
    """Derived files and stamps of drives that left the lake, and folders of views that an
    older release derived."""
    root = derived_dir(lake)
    if not root.exists():
        return
    for folder in root.iterdir():
        if folder.is_dir() and folder.name not in (*DERIVED_VIEWS, STAMPS_DIR, COMPACT_DIR):
            shutil.rmtree(folder)
    for path in root.glob("*/*/*/*.parquet"):
        if path.stem not in drive_ids and not path.name.startswith("_"):
            path.unlink()
    for path in (root / STAMPS_DIR).glob("*.json"):
        if path.stem not in drive_ids:
            path.unlink()
