"""Re-ingest a simulated cohort's raw drives with this tree's code, re-run some processors, and
print the per-step measures: a ~3 minute loop for processor work, against ~20 for heldout_eval.

    python -m benchmarks.reprocess_cohort SRC LAKE [--only stoplines,motion]

SRC is a `drivelake sim` output (a held-out run keeps one: `<tmp>/src`). LAKE is created, with
the demo's profile settings, on the first call; later calls reuse its ingest and redo only the
processors named. The baseline to compare with is the same command run from another commit
(a `git worktree` with its own `pip install -e` in a second venv: an editable install's import
hook maps `drivelake` to its own tree whatever PYTHONPATH says).
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from drivelake.demo import PROFILE_OVERRIDES
from drivelake.evaluation import evaluate
from drivelake.evaluation.run import report_lines
from drivelake.ingest.marks import import_marks
from drivelake.ingest.pipeline import ingest
from drivelake.processors.engine import run
from drivelake.warehouse import Lake


def ingest_cohort(raw: Path, lake: Lake) -> None:
    """Ingest a sim cohort's raw drives, with the demo's processor settings added to each
    profile (once), and import its marks."""
    for profile in raw.glob("*/profile.toml"):
        if PROFILE_OVERRIDES not in profile.read_text():
            profile.write_text(profile.read_text() + PROFILE_OVERRIDES)
    ingest(raw, lake, progress=False, echo=lambda _l: None)
    with lake.writer():
        import_marks(raw / "marks.csv", lake)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", type=Path)
    parser.add_argument("lake", type=Path)
    parser.add_argument("--only", default="stoplines,motion")
    args = parser.parse_args()
    t0 = time.perf_counter()
    if not args.lake.exists():
        raw = args.lake.parent / f"{args.lake.name}_src"  # the profiles get edited: a copy
        shutil.copytree(args.src, raw)
        ingest_cohort(raw, Lake(args.lake))
        print(f"ingest: {time.perf_counter() - t0:.0f} s")
    t0 = time.perf_counter()
    failed = run(Lake(args.lake), only=args.only.split(","), force=True, workers=2,
                 echo=lambda _l: None, progress=False)
    print(f"{args.only}: {time.perf_counter() - t0:.0f} s, {failed} failed runs")
    report, _ = evaluate(Lake(args.lake), args.src / "truth")
    for line in report_lines(report):
        print(line)


if __name__ == "__main__":
    main()
