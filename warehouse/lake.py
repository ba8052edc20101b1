"""The lake on disk: where each table's files live and how they are written.

One table = one folder. Per-drive tables are hive-partitioned
(`participant_id=…/drive_date=…/<drive_id>.parquet`); study-level tables (marks, runs) hold
one file per batch. Every write is atomic (temp file, fsync, rename), so a reader or a crash
only ever sees the previous file or the new one.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import os
import shutil
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO, Final

import pyarrow as pa
import pyarrow.parquet as pq

from drivelake.warehouse.schemas import TABLES, TableSpec, spec

LAKE_ENV: Final = "DRIVELAKE_LAKE"
DEFAULT_LAKE_DIR: Final = "drivelake_lake"
ROW_GROUP_ROWS: Final = 64_000
VERSIONS_FILE: Final = "_schema_versions"  # which schema versions a table's files were written in
STAGING: Final = ".staging"  # files written by workers, committed (renamed) by the lock holder
LOCK_WAIT_S: Final = 30.0
MANIFEST: Final = "derived/_manifest.json"  # see manifest_path


class LakeError(RuntimeError):
    """A lake that cannot be used as asked; the message names the folder and what to do."""


class LakeLocked(LakeError):
    """Another writer holds the lake."""


def resolve_root(lake: str | os.PathLike | None = None) -> Path:
    """`--lake PATH`, else `$DRIVELAKE_LAKE`, else `./drivelake_lake`."""
    chosen = lake or os.environ.get(LAKE_ENV) or DEFAULT_LAKE_DIR
    return Path(chosen).expanduser().resolve()


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _conform(table: pa.Table, table_spec: TableSpec) -> pa.Table:
    """Columns in declared order and type; missing nullable columns become nulls."""
    unknown = set(table.column_names) - set(table_spec.columns)
    if unknown:
        raise ValueError(f"{table_spec.name}: undeclared columns {sorted(unknown)}")
    arrays = []
    for field in table_spec.schema:
        if field.name in table.column_names:
            arrays.append(table[field.name].cast(field.type))
        elif field.nullable:
            arrays.append(pa.nulls(table.num_rows, field.type))
        else:
            raise ValueError(f"{table_spec.name}: required column {field.name!r} missing")
    out = pa.Table.from_arrays(arrays, schema=table_spec.schema)
    meta = {b"drivelake.table": table_spec.name.encode(),
            b"drivelake.schema_version": str(table_spec.version).encode()}
    return out.replace_schema_metadata(meta)


def _sorted(table: pa.Table, table_spec: TableSpec) -> pa.Table:
    """Rows in the table's key order (files then prune on the keys' statistics)."""
    return table.sort_by([(k, "ascending") for k in table_spec.sort_keys])


@contextmanager
def _atomic_file(path: Path) -> Iterator[BinaryIO]:
    """A file handle whose content replaces `path` only once it is complete (temp, fsync,
    rename): a reader or a crash sees the old file or the whole new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        with open(tmp, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    _fsync_dir(path.parent)


def write_parquet_atomic(table: pa.Table, path: Path) -> None:
    """Write `table` to `path` atomically."""
    with _atomic_file(path) as fh:
        pq.write_table(table, fh, row_group_size=ROW_GROUP_ROWS, compression="zstd",
                       write_statistics=True)


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write a small file (a stamp) atomically."""
    with _atomic_file(path) as fh:
        fh.write(data)


def has_data_file(folder: Path, pattern: str) -> bool:
    """Whether `folder` holds a file matching `pattern` that is data, not a `_schema.parquet`
    or other underscore file (stops at the first one found)."""
    return folder.is_dir() and any(not p.name.startswith("_") for p in folder.glob(pattern))


class Lake:
    """A lake rooted at one folder; the only code that knows paths and partitions."""

    def __init__(self, root: str | os.PathLike | None = None):
        self.root = resolve_root(root)

    def require(self) -> Lake:
        """This lake, if it exists: every reading command starts here (a typo is an error,
        not an empty result)."""
        if self.root.is_file():
            raise LakeError(f"{self.root}: a file, not a lake folder (--lake names a folder)")
        if not self.root.is_dir():
            raise LakeError(f"{self.root}: no lake here (check --lake or $DRIVELAKE_LAKE; "
                            f"`drivelake ingest SRC --lake {self.root}` creates one)")
        if not any((self.root / t).is_dir() for t in TABLES):
            raise LakeError(f"{self.root}: not a drivelake lake (none of its tables); "
                            f"`drivelake ingest SRC --lake {self.root}` fills it")
        return self

    def manifest_path(self) -> Path:
        """The derived tables' manifest (`warehouse.derive`): present only while they stand
        for every table file, so every write below removes it first."""
        return self.root / MANIFEST

    def table_dir(self, name: str) -> Path:
        return self.root / spec(name).name

    @staticmethod
    def _pattern(name: str) -> str:
        return "*/*/*.parquet" if spec(name).per_drive else "*.parquet"

    def table_glob(self, name: str) -> str:
        return str(self.table_dir(name) / self._pattern(name))

    def files(self, name: str) -> list[Path]:
        """The table's data files (not the `_schema.parquet` a catalog export leaves)."""
        base = self.table_dir(name)
        return sorted(p for p in base.glob(self._pattern(name))
                      if not p.name.startswith("_")) if base.exists() else []

    def has_files(self, name: str) -> bool:
        """Whether table `name` has a data file (stops at the first one found)."""
        return has_data_file(self.table_dir(name), self._pattern(name))

    def drive_path(self, name: str, participant_id: str, drive_date: dt.date,
                   drive_id: str) -> Path:
        return Path(self.drive_file(name, participant_id, drive_date.isoformat(), drive_id))

    def drive_file(self, name: str, participant_id: str, drive_date: str, drive_id: str) -> str:
        """`drive_path` as a string from an ISO date (cheap enough for every drive of a study
        on every connect)."""
        return os.path.join(self.root, name, f"participant_id={participant_id}",
                            f"drive_date={drive_date}", f"{drive_id}.parquet")

    def write_drive(self, name: str, table: pa.Table, participant_id: str,
                    drive_date: dt.date, drive_id: str) -> Path:
        """Replace drive `drive_id`'s file of table `name` (sorted by key), atomically."""
        staging = self.staging_dir()
        try:
            staged = self.stage_drive(name, table, staging, drive_id)
            return self.commit_drive(name, staged, participant_id, drive_date, drive_id)
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    def staging_dir(self, run: str | None = None) -> Path:
        """A folder inside the lake (so renames out of it are atomic) that no table reads."""
        return self.root / STAGING / (run or f"{os.getpid()}-{uuid.uuid4().hex[:8]}")

    def stage_drive(self, name: str, table: pa.Table, staging: Path, drive_id: str) -> Path:
        """Write a drive's table file, conformed and sorted, into `staging` (any process may)."""
        table_spec = spec(name)
        if not table_spec.per_drive:
            raise ValueError(f"{name} is not a per-drive table")
        conformed = _sorted(_conform(table, table_spec), table_spec)
        path = staging / name / f"{drive_id}.parquet"
        write_parquet_atomic(conformed, path)
        return path

    def _note_version(self, name: str) -> None:
        """Before a file lands in table `name`: the derived tables no longer stand for the
        lake, and the file's schema version is recorded. The record starts
        with the table's first file; a table that has files but no record (an older writer)
        never gets one, so its files are always read as possibly different."""
        self.manifest_path().unlink(missing_ok=True)
        record = self.table_dir(name) / VERSIONS_FILE
        version = str(spec(name).version)
        if record.exists():
            known = set(record.read_text().split())
            if version not in known:
                write_bytes_atomic(record, "\n".join(sorted(known | {version})).encode())
        elif not self.files(name):
            write_bytes_atomic(record, version.encode())

    def uniform(self, name: str) -> bool:
        """Whether every file of table `name` has the current declared schema (readers may
        then bind to one file's schema instead of every file's)."""
        record = self.table_dir(name) / VERSIONS_FILE
        return record.exists() and record.read_text().split() == [str(spec(name).version)]

    def commit_drive(self, name: str, staged: Path, participant_id: str, drive_date: dt.date,
                     drive_id: str) -> Path:
        """Move a staged file into the table (atomic rename); drop the drive's stale copies."""
        path = self.drive_path(name, participant_id, drive_date, drive_id)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._note_version(name)
        os.replace(staged, path)
        _fsync_dir(path.parent)
        copies = self.table_dir(name).glob(f"participant_id={participant_id}/*/{drive_id}.parquet")
        for stale in copies:
            if stale != path:  # the drive moved partition (e.g. a corrected time zone)
                stale.unlink()
        return path

    def write_batch(self, name: str, table: pa.Table, file_stem: str) -> Path:
        """Write one file of a study-level table (marks, runs), atomically."""
        table_spec = spec(name)
        if table_spec.per_drive:
            raise ValueError(f"{name} is a per-drive table")
        conformed = _sorted(_conform(table, table_spec), table_spec)
        path = self.table_dir(name) / f"{file_stem}.parquet"
        self._note_version(name)
        write_parquet_atomic(conformed, path)
        return path

    def read(self, name: str) -> pa.Table:
        """Every file of table `name` as one Arrow table in the declared schema (small tables)."""
        table_spec = spec(name)
        parts = [_conform(pq.read_table(p, partitioning=None), table_spec)
                 for p in self.files(name)]
        return pa.concat_tables(parts) if parts else table_spec.schema.empty_table()

    @contextmanager
    def writer(self, wait_s: float | None = None) -> Iterator[Lake]:
        """Hold the lake's single-writer lock; raise LakeLocked after `wait_s` (default 30 s)."""
        wait_s = LOCK_WAIT_S if wait_s is None else wait_s
        if self.root.is_file():
            raise LakeError(f"{self.root}: a file, not a lake folder (--lake names a folder)")
        lock_path = self.root / ".writer.lock"
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fh = open(lock_path, "a+")
        except OSError as exc:
            raise LakeError(f"{self.root}: cannot write to the lake ({exc.strerror}); "
                            f"writing needs a folder you may write to") from None
        with fh:
            deadline = time.monotonic() + wait_s
            while True:
                try:
                    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() >= deadline:
                        fh.seek(0)
                        holder = fh.read().strip() or "another process"
                        raise LakeLocked(
                            f"{self.root}: lake is being written by {holder}") from None
                    time.sleep(0.2)
            fh.seek(0)
            fh.truncate()
            fh.write(f"pid {os.getpid()}")
            fh.flush()
            for stale in self.root.rglob(".*.tmp"):  # left by a writer that was killed
                stale.unlink(missing_ok=True)
            shutil.rmtree(self.root / STAGING, ignore_errors=True)  # and never committed
            try:
                yield self
            finally:
                fh.seek(0)
                fh.truncate()
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
