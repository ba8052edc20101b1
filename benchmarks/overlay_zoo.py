"""Overlay reading on real frames of cameras the reader was not built on (`overlay-zoo`).

    python -m benchmarks.overlay_zoo

For each frame in `benchmarks/data/overlay_zoo_truth.csv` (transcribed from each folder's
SOURCE.md): what `overlay detect` proposes, and whether the date, the time (to the second) and
the speed read with that proposal equal the truth. Prints one line per frame and the totals;
this is the figure to move, measured on cameras no rule was tuned on.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

from drivelake.ingest.overlay.parse import SPEED_UNITS_MPS
from drivelake.ingest.overlay.per_file import proposed_camera, read_file

ZOO = Path(__file__).resolve().parents[2] / "shared" / "realdata" / "overlay-zoo"
TRUTH = Path(__file__).resolve().parent / "data" / "overlay_zoo_truth.csv"


def position_right(row: dict[str, str], record: dict[str, object] | None) -> bool | None:
    """Whether the position read equals the one shown (to its shown digits); None where the
    frame shows none."""
    if not row["lat_deg"]:
        return None
    got = (record or {}).get("lat_deg"), (record or {}).get("lon_deg")
    return None not in got and all(abs(float(g) - float(row[k])) < 5e-7
                                   for g, k in zip(got, ("lat_deg", "lon_deg"), strict=True))


def judge(row: dict[str, str], record: dict[str, object] | None) -> tuple[bool, bool, bool]:
    """(date right, time right, speed right); a field not shown is right when none is read."""
    shown = str(record.get("time") or "") if record else ""
    date_ok = (shown[:10] == row["date"]) if row["date"] else True
    time_ok = shown.rpartition("T")[2][:8] == row["time"]  # a time-only overlay: no date part
    speed = record.get("speed_mps") if record else None
    if row["speed"]:
        truth_mps = float(row["speed"]) * SPEED_UNITS_MPS[row["unit"]]
        speed_ok = speed is not None and abs(float(speed) - truth_mps) < 0.01
    else:
        speed_ok = speed is None
    return date_ok, time_ok, speed_ok


def main() -> None:
    rows = list(csv.DictReader(TRUTH.open()))
    totals = [0, 0, 0, 0]
    positions = [0, 0]  # read right, shown
    by_file: dict[str, list[dict[str, object]] | str] = {}
    for row in rows:
        path = ZOO / row["path"]
        t0 = time.perf_counter()
        if row["path"] not in by_file:
            try:
                camera, _ = proposed_camera(path)
                by_file[row["path"]] = read_file(path, camera)
            except ValueError as exc:
                by_file[row["path"]] = str(exc)
        got = by_file[row["path"]]
        frame = int(row["frame"])
        record = got[frame] if isinstance(got, list) and len(got) > frame else None
        verdict = judge(row, record)
        exact = all(verdict)
        for i, ok in enumerate((*verdict, exact)):
            totals[i] += ok
        position = position_right(row, record)
        if position is not None:
            positions[0] += position
            positions[1] += 1
        shown = (f"time {record['time']} speed {record['speed_mps']}"
                 f"{'' if position is None else f' position {position}'}" if record
                 else f"nothing read ({got if isinstance(got, str) else 'no such frame'})")
        print(f"{'EXACT' if exact else 'wrong':5s} {row['path']}#{row['frame']}: {shown[:110]}"
              f"  [{time.perf_counter() - t0:.1f} s]")
    n = len(rows)
    print(f"\n{n} frames: date {totals[0]}/{n}, time {totals[1]}/{n}, speed {totals[2]}/{n}, "
          f"all three exact {totals[3]}/{n}; position {positions[0]}/{positions[1]} of the "
          f"frames that show one")


if __name__ == "__main__":
    main()
