"""`drivelake status`: what the lake holds and what is left to do, as a table or JSON.

Per drive: visits, and each processor's state: `current` (its last run matches the code, the
parameters, the profile sections it reads and the frames), `stale` (it ran, but one of those
changed since), `failed` (its last run failed), `no_input` (the drive has no video for it) or
`not_run`. Then the marks no drive passed and the last errors.
"""

from __future__ import annotations

from typing import Any

from drivelake.processors.engine import plan
from drivelake.processors.registry import PROCESSORS
from drivelake.warehouse import Lake, connect, records

N_ERRORS = 5


def lake_status(lake: Lake) -> dict[str, Any]:
    """The status report as plain data."""
    con = connect(lake.require())
    jobs, _, broken = plan(lake)
    to_do = {(j.drive_id, n) for j in [*jobs, *broken] for n in j.processors}
    last = {(r["drive_id"], r["step"]): r["status"] for r in records(con, """
        SELECT drive_id, step, arg_max(status, started_utc) AS status FROM runs
        WHERE drive_id IS NOT NULL GROUP BY ALL""")}
    ran_ok = {(r["drive_id"], r["step"]) for r in records(con, """
        SELECT DISTINCT drive_id, step FROM runs WHERE status IN ('ok', 'no_input')""")}
    drives = records(con, """
        SELECT d.participant_id, d.drive_id, d.drive_date,
               count(v.visit_id) AS visits, count(v.visit_id) FILTER (v.reason IS NULL) AS usable
        FROM drives d LEFT JOIN visits v USING (participant_id, drive_id)
        GROUP BY ALL ORDER BY 1, 2""")
    for drive in drives:
        key = drive["drive_id"]
        for name in PROCESSORS:
            state = last.get((key, name), "not_run")
            if (key, name) in to_do:
                state = ("failed" if state == "failed" else
                         "stale" if (key, name) in ran_ok else "not_run")
            elif state == "ok":
                state = "current"
            drive[name] = state
    unpassed = [r["mark_id"] for r in records(con, "SELECT mark_id FROM mark_passes "
                                                   "WHERE n_visits = 0 ORDER BY 1")]
    errors = records(con, f"""SELECT started_utc, step, drive_id, message FROM runs
                              WHERE status = 'failed' ORDER BY started_utc DESC
                              LIMIT {N_ERRORS}""")
    return {"lake": str(lake.root), "drives": drives, "marks_without_passes": unpassed,
            "last_errors": errors}


def status_lines(status: dict[str, Any]) -> list[str]:
    """The report as the table `drivelake status` prints."""
    drives = status["drives"]
    columns = ["drive_id", "visits", "usable", *PROCESSORS]
    cells = [[str(d[c]) for c in columns] for d in drives]
    widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(columns)]
    lines = [f"lake {status['lake']}: {len(drives)} drive(s)",
             "  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    counts = {s: sum(d[n] == s for d in drives for n in PROCESSORS)
              for s in ("current", "stale", "not_run", "failed", "no_input")}
    lines.append("processor runs: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
    marks = status["marks_without_passes"]
    listed = f" ({', '.join(marks)})" if marks else ""
    lines.append(f"marks without passes: {len(marks)}{listed}")
    for e in status["last_errors"]:
        lines.append(f"error {e['started_utc']:%Y-%m-%d %H:%M} {e['step']} {e['drive_id']}: "
                     f"{(e['message'] or '').splitlines()[0] if e['message'] else ''}")
    return lines
