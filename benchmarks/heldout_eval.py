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
from evaluation.plots import write_plots
from evaluation.run import report_lines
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
          f"{report['n_truth']} truth visits")
    for line in report_lines(report):
        print(line)
    print(f"plots in {args.plots}; lake in {lake.root}")


if __name__ == "__main__":
    main()
