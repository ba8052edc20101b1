"""The README's results: the whole pipeline on held-out simulated cohorts against their truth.

    python -m benchmarks.heldout_eval [--seed 5150] [--presets default,hard] [--participants 3]
                                      [--drives 6] [--seconds 55] [--fps 30]
                                      [--plots heldout_evaluation]

Per preset, a cohort no rule was tuned on (seed 5150 was first used for this table) goes
through sim -> ingest -> marks -> process -> evaluate with the demo's processor settings; prints
Table 1 against the criteria and the physical truth, head pose per yaw bin, scans per zone and
the per-step lines, and writes `<plots>/<preset>/` (figures and evaluation.json). The cohorts
and lakes stay in a temporary folder, printed at the end, for `benchmarks.reprocess_cohort`.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from benchmarks.reprocess_cohort import ingest_cohort
from drivelake.evaluation import evaluate
from drivelake.evaluation.plots import write_plots
from drivelake.evaluation.run import report_lines
from drivelake.processors.engine import run
from drivelake.sim.cli import parse_size
from drivelake.sim.cohort import simulate
from drivelake.warehouse import Lake


def heldout(preset: str, args: argparse.Namespace, root: Path) -> None:
    t0 = time.perf_counter()
    src = root / preset / "src"
    simulate(src, args.participants, args.drives, args.seed, parse_size(args.size),
             fps=args.fps, duration_s=args.seconds, workers=2, preset=preset)
    lake = Lake(root / preset / "lake")
    ingest_cohort(src, lake)
    failed = run(lake, workers=2, echo=lambda _l: None, progress=False)
    report, pairs = evaluate(lake, src / "truth")
    plots = Path(args.plots) / preset
    write_plots(report, pairs, plots)
    (plots / "evaluation.json").write_text(json.dumps(report, indent=2, default=str))
    print(f"\n## held-out cohort, preset {preset}: seed {args.seed}, {args.participants} x "
          f"{args.drives} drives x {args.seconds:g} s at {args.size}, {args.fps:g} fps; {failed} "
          f"failed processor "
          f"runs; {time.perf_counter() - t0:.0f} s")
    for line in report_lines(report):
        print(line)
    print(f"plots in {plots}; cohort in {src}; lake in {lake.root}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=5150)
    parser.add_argument("--presets", default="default,hard")
    parser.add_argument("--participants", type=int, default=3)
    parser.add_argument("--drives", type=int, default=6)
    parser.add_argument("--seconds", type=float, default=55.0)
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--plots", default="heldout_evaluation")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="drivelake_heldout_"))
    for preset in args.presets.split(","):
        heldout(preset, args, root)


if __name__ == "__main__":
    main()
