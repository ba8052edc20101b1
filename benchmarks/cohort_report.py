"""`drivelake report` at study scale (10,000 visits by default), tables generated directly.

    python -m benchmarks.cohort_report [--drives 100] [--visits-per-drive 100] [--keep DIR]

The lake is views_latency's (20 participants, a stop sign and a glance left before every
mark), with the participants split into two groups. Printed in the same run: connect plus
`visit_summary` over every visit (the baseline), then the whole report (connect, the marts,
bootstrap comparisons, six plots, CSVs, HTML), and their ratio. Target: report <= 15 s.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import pyarrow as pa

from benchmarks.views_latency import build
from drivelake.cohort.report import build_report
from drivelake.warehouse import Lake, connect
from drivelake.warehouse.derive import refresh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--drives", type=int, default=100)
    parser.add_argument("--visits-per-drive", type=int, default=100)
    parser.add_argument("--keep", type=Path, help="build the lake here and keep it (reused)")
    args = parser.parse_args()
    lake = Lake(args.keep or tempfile.mkdtemp(prefix="drivelake_bench_report_"))
    if not lake.files("drives"):
        t0 = time.perf_counter()
        build(lake, args.drives, args.visits_per_drive, 30.0)
        lake.write_batch("participants", pa.Table.from_pylist(
            [{"participant_id": f"P{p:02d}", "group_label": ("vfl", "control")[p % 2]}
             for p in range(20)]), "participants")
        with lake.writer():
            refresh(lake, echo=lambda _l: None, workers=2)
        print(f"generated and derived {args.drives} drives in {time.perf_counter() - t0:.0f} s")
    t0 = time.perf_counter()
    con = connect(lake)
    n_visits = con.sql("SELECT * FROM visit_summary").arrow().read_all().num_rows
    t_summary = time.perf_counter() - t0
    out = Path(tempfile.mkdtemp(prefix="drivelake_bench_report_out_"))
    t0 = time.perf_counter()
    build_report(lake, out, progress=False, echo=lambda _l: None)
    t_report = time.perf_counter() - t0
    print(f"connect + visit_summary ({n_visits} visits): {t_summary:.2f} s")
    print(f"report (marts, comparisons, 6 plots, CSVs, HTML): {t_report:.2f} s "
          f"(target <= 15 s); {t_report / t_summary:.1f}x the visit_summary read")
    shutil.rmtree(out)
    if not args.keep:
        shutil.rmtree(lake.root)


if __name__ == "__main__":
    main()
