"""The evaluate page's data: `drivelake evaluate` on the truth file the annotate page writes.

Table 1 and Figure 10 as the command makes them, and the visits whose bounds are furthest off
(entry plus exit time error; a missed visit first), each linked to its Rerun recording.
"""

from __future__ import annotations

import math
import tempfile
import threading
from pathlib import Path
from typing import Any, Final

from drivelake.evaluation.measures import Pair
from drivelake.evaluation.truth import FOLDER_FILES, TruthError
from drivelake.review.files import revision
from drivelake.warehouse import Lake

N_WORST: Final = 10


def has_truth(truth: Path) -> bool:
    path = truth / FOLDER_FILES[1]
    return path.exists() and len(path.read_text().splitlines()) > 1


def _error_s(pair: Pair) -> float:
    est, tru = pair.estimate, pair.truth
    if est is None or None in (est.entry_s, est.exit_s, tru.entry_s, tru.exit_s):
        return math.inf
    return abs(est.entry_s - tru.entry_s) + abs(est.exit_s - tru.exit_s)


def worst(pairs: list[Pair], n: int = N_WORST) -> list[dict[str, Any]]:
    ranked = sorted(pairs, key=_error_s, reverse=True)[:n]
    return [{"visit_id": p.estimate.visit_id if p.estimate else None,
             "drive_id": p.truth.drive_id, "mark_id": p.truth.mark_id,
             "error_s": None if math.isinf(_error_s(p)) else round(_error_s(p), 2),
             "truth_signage": p.truth.signage, "estimated_signage":
             p.estimate.signage if p.estimate else None,
             "truth_maneuver": p.truth.maneuver,
             "estimated_maneuver": p.estimate.maneuver if p.estimate else None}
            for p in ranked]


class Evaluations:
    """The page asks for the tables, then the figure: the tables' request runs `evaluate`
    (always fresh: the lake may have been reprocessed), the figure's reuses that run while the
    truth file is unchanged."""

    def __init__(self, lake: Lake, truth: Path) -> None:
        self.lake, self.truth = lake, truth
        self.last: tuple[str, dict[str, Any]] | None = None
        self.lock = threading.Lock()

    def get(self, fresh: bool) -> dict[str, Any]:
        with self.lock:
            key = revision(self.truth / FOLDER_FILES[1])
            if fresh or self.last is None or self.last[0] != key:
                self.last = (key, evaluation(self.lake, self.truth))
            return self.last[1]


def evaluation(lake: Lake, truth: Path) -> dict[str, Any]:
    """Table 1 rows, the worst visits and Figure 10 as PNG bytes (under `figure10`)."""
    from drivelake.evaluation import evaluate
    from drivelake.evaluation.plots import COLUMNS, figure10, table1_rows

    if not has_truth(truth):
        return {"n_truth": 0, "message": f"no annotated visits in {truth} yet"}
    try:
        report, pairs = evaluate(lake, truth)
    except TruthError as exc:
        return {"n_truth": 0, "message": str(exc)}
    with tempfile.TemporaryDirectory() as tmp:
        png = figure10(pairs, Path(tmp) / "figure10.png").read_bytes()
    return {"n_truth": report["n_truth"], "columns": [list(c) for c in COLUMNS],
            "table1": table1_rows(report), "worst": worst(pairs), "figure10": png,
            "missed": report["missed_truth"]}
