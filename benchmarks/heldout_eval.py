"""The README's results: the whole pipeline on a held-out simulated cohort against its truth.

    python -m benchmarks.heldout_eval [--seed 99] [--participants 2] [--drives 2] [--seconds 55]

A cohort the demo never saw (another seed), with the demo's processor settings, goes through
sim -> ingest -> marks -> process -> evaluate; prints Table 1 beside the paper's row and the
failures, and writes the figures to --plots.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from benchmarks.reprocess_cohort import ingest_cohort
from evaluation import evaluate
from evaluation.plots import table1_markdown, write_plots
from evaluation.run import step_lines
from processors.engine import run
from sim.cli import parse_size
from sim.cohort import simulate
from warehouse import Lake


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=99)
    parser.add_argument("--participants", type=int, default=2)
    parser.add_argument("--drives", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=55.0)
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--plots", default="heldout_evaluation")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="drivelake_heldout_"))
    src = root / "src"
    simulate(src, args.participants, args.drives, args.seed, parse_size(args.size),
             duration_s=args.seconds, workers=2)
    lake = Lake(root / "lake")
    ingest_cohort(src, lake)
    failed = run(lake, workers=2, echo=lambda _l: None, progress=False)
    report, pairs = evaluate(lake, src / "truth")
    write_plots(report, pairs, args.plots)
    print(f"held-out cohort: seed {args.seed}, {args.participants} x {args.drives} drives x "
          f"{args.seconds:g} s at {args.size}; {failed} failed processor runs; "
          f"{report['n_truth']} truth visits, {report['n_matched']} matched, "
          f"{report['n_with_bounds']} with bounds, {report['n_extra']} extra")
    print(table1_markdown(report), end="")
    print(f"entry within 1 s: {report['entry_time_error_s']['within_1s']}, within 10 m: "
          f"{report['entry_distance_error_m']['within_10m']}, Dice > 0.75: "
          f"{report['overlap_dice']['above_0_75']}")
    for key in ("scan_count_diff_bounds", "scan_count_diff_window"):
        print(f"{key}: {report[key]}")
    for line in step_lines(report):
        print(line)
    print(f"failures: {report['failures']}; plots in {args.plots}; lake in {lake.root}")


if __name__ == "__main__":
    main()
