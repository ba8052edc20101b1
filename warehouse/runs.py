"""The `runs` table: what ran on which drive, with which code and parameters, and how it ended.

One file per command invocation, rewritten atomically after every record, so a crash loses at
most the record of the drive that was in progress.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import time
import uuid
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import pyarrow as pa

from drivelake.warehouse.lake import Lake


def params_hash(params: Mapping[str, Any]) -> str:
    """A stable short hash of a parameter mapping (key order does not matter)."""
    canon = json.dumps(params, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


@dataclass
class RunLog:
    """Collects run records of one command invocation and persists them as they come."""

    lake: Lake
    run_id: str = field(default_factory=lambda: dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%S")
                        + "_" + uuid.uuid4().hex[:6])
    records: list[dict[str, Any]] = field(default_factory=list)

    def add(self, *, step: str, status: str, participant_id: str | None = None,
            drive_id: str | None = None, code_version: str = "", params: str = "",
            source: str = "", started_utc: dt.datetime | None = None,
            duration_s: float | None = None, message: str = "") -> None:
        self.records.append({
            "run_id": self.run_id, "participant_id": participant_id, "drive_id": drive_id,
            "step": step, "code_version": code_version, "params_hash": params, "source": source,
            "started_utc": started_utc or dt.datetime.now(dt.UTC), "duration_s": duration_s,
            "status": status, "message": message})
        self.lake.write_batch("runs", pa.Table.from_pylist(self.records), self.run_id)

    @contextmanager
    def timed(self, **fields: Any) -> Iterator[dict[str, Any]]:
        """Record one step: `ok` when the block ends, `failed` with the error when it raises.

        The block may set `outcome["participant_id"]`, `["drive_id"]` or `["message"]`.
        """
        outcome: dict[str, Any] = {}
        started, t0 = dt.datetime.now(dt.UTC), time.perf_counter()
        try:
            yield outcome
        except Exception as exc:
            outcome.pop("status", None)
            self.add(**{**fields, **outcome}, status="failed", started_utc=started,
                     duration_s=time.perf_counter() - t0,
                     message=outcome.get("message") or f"{type(exc).__name__}: {exc}")
            raise
        status = outcome.pop("status", "ok")
        self.add(**{**fields, **outcome}, status=status, started_utc=started,
                 duration_s=time.perf_counter() - t0)
