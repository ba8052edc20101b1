"""`process --executor dask`: the same tables as the local pool, and faults end cleanly."""

from __future__ import annotations

import os
import shutil
import signal
import threading
import time

import pytest

from drivelake.processors.engine import run
from drivelake.warehouse import Lake, connect

distributed = pytest.importorskip("distributed")
PROCESSORS = ["stoplines", "motion"]
TABLES = ("stopline_peaks", "stopline_crossings", "motion", "turns")


def _copy(ingested, tmp_path, name) -> Lake:
    shutil.copytree(ingested, tmp_path / name)
    return Lake(tmp_path / name)


def _rows(lake: Lake) -> dict[str, list[tuple]]:
    con = connect(lake)
    return {t: con.execute(f"SELECT * FROM {t} ORDER BY ALL").fetchall() for t in TABLES}


def _no_partial_files(lake: Lake) -> None:
    assert not list(lake.root.rglob("*.tmp"))
    assert not [p for p in (lake.root / ".staging").rglob("*") if p.is_file()] \
        if (lake.root / ".staging").exists() else True
    for table in TABLES:
        names = [p.name for p in lake.files(table)]
        assert len(names) == len(set(names)), f"{table}: a drive's file twice"


def test_a_two_worker_local_cluster_writes_what_the_local_pool_writes(ingested, tmp_path):
    local, dask = _copy(ingested, tmp_path, "local"), _copy(ingested, tmp_path, "dask")
    quiet = {"echo": lambda _l: None, "progress": False}
    assert run(local, only=PROCESSORS, workers=2, **quiet) == 0
    assert run(dask, only=PROCESSORS, workers=2, executor="dask", **quiet) == 0
    assert _rows(local) == _rows(dask)
    assert _rows(dask)["motion"]
    _no_partial_files(dask)


def _kill_a_busy_worker(address: str, done: threading.Event) -> None:
    """As soon as a worker is running a task, SIGKILL its process (the nanny restarts it)."""
    with distributed.Client(address) as client:
        pids = client.run(os.getpid)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                os.kill(pids[busy[0]], signal.SIGKILL)
                done.set()
                return
            time.sleep(0.05)


def test_a_killed_worker_and_a_failing_drive_end_done_or_failed_and_a_rerun_completes(
        ingested, tmp_path):
    lake = _copy(ingested, tmp_path, "lake")
    con = connect(lake)
    [(broken_drive, scene_files)] = con.execute(
        "SELECT drive_id, scene_files FROM drives ORDER BY drive_id LIMIT 1").fetchall()
    hidden = [f + ".away" for f in scene_files]
    for f, h in zip(scene_files, hidden, strict=True):  # this drive's video keeps failing
        os.rename(f, h)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    killed = threading.Event()
    killer = threading.Thread(target=_kill_a_busy_worker, args=(cluster.scheduler_address, killed))
    try:
        killer.start()
        lines: list[str] = []
        failures = run(lake, only=PROCESSORS + ["objects"], executor="dask",
                       scheduler=cluster.scheduler_address, echo=lines.append, progress=False)
        killer.join()
    finally:
        cluster.close()
    assert killed.is_set()
    status = dict(((d, s), st) for d, s, st in connect(lake).execute(
        "SELECT drive_id, step, arg_max(status, started_utc) FROM runs WHERE step != 'ingest' "
        "GROUP BY ALL").fetchall())
    assert failures == 3 and all(status[(broken_drive, s)] == "failed"
                                 for s in PROCESSORS + ["objects"])
    assert all(v == "ok" for (d, _s), v in status.items() if d != broken_drive)
    assert any(broken_drive in line and "scene" in line for line in lines)
    _no_partial_files(lake)
    for f, h in zip(scene_files, hidden, strict=True):
        os.rename(h, f)
    lines.clear()
    assert run(lake, only=PROCESSORS + ["objects"], echo=lines.append, progress=False) == 0
    notes = [line for line in lines if line.startswith("note:")]
    assert notes and all("current" in line and broken_drive not in line for line in notes)
    assert sum(line.startswith(broken_drive) for line in lines) == 1  # its summary row: re-ran
    assert connect(lake).execute(f"SELECT count(*) FROM motion WHERE drive_id = '{broken_drive}'"
                                 ).fetchone()[0] > 0
    _no_partial_files(lake)
