"""The paper's Figure 10 (entry time, entry distance, overlap histograms) and Table 1."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drivelake.evaluation.measures import Pair, dice

PAPER_ROW = {"label": "paper (190 visits)", "n": 190, "signage": "100%", "maneuver": "94%",
             "entry_s": "0.2 [0.1-0.54]", "entry_m": "1.1 [0.4-4.9]", "dice": "0.88 [0.82-0.93]"}


def _bounded(pairs: list[Pair]) -> list[Pair]:
    return [p for p in pairs if p.estimate is not None and p.estimate.has_bounds
            and p.truth.has_bounds]


def figure10(pairs: list[Pair], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bounded = _bounded(pairs)
    panels = [
        ("A: entry time error (s)", [abs(p.estimate.entry_s - p.truth.entry_s) for p in bounded]),
        ("B: entry distance error (m)", [abs(p.estimate.entry_dist_m - p.truth.entry_dist_m)
                                         for p in bounded if p.estimate.entry_dist_m is not None
                                         and p.truth.entry_dist_m is not None]),
        ("C: bounds overlap (Dice)", [dice((p.truth.entry_s, p.truth.exit_s),
                                           (p.estimate.entry_s, p.estimate.exit_s))
                                      for p in bounded]),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (title, values) in zip(axes, panels, strict=True):
        if values:
            ax.hist(values, bins=20, color="#4878b0", edgecolor="white")
            ax.axvline(float(np.median(values)), color="k", ls="--", lw=1.2,
                       label=f"median {np.median(values):.2f}")
            ax.legend()
        else:
            ax.text(0.5, 0.5, "no visits with bounds", ha="center", transform=ax.transAxes)
        ax.set(title=title, ylabel="visits")
    fig.suptitle(f"Intersection bounds against truth ({len(bounded)} of {len(pairs)} truth "
                 f"visits have estimated bounds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.0%}"


def _iqr(summary: dict[str, Any]) -> str:
    if not summary.get("n"):
        return "-"
    return f"{summary['median']:.2f} [{summary['q25']:.2f}-{summary['q75']:.2f}]"


def table1_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    groups = [("all", report)]
    groups += [(f"signage {k}", v) for k, v in report["by_signage"].items()]
    groups += [(f"maneuver {k}", v) for k, v in report["by_maneuver"].items()]
    groups += [(f"lighting {k}", v) for k, v in report.get("by_lighting", {}).items()]
    rows = [{"label": label, "n": m["n_truth"], "signage": _pct(m["signage_accuracy"]),
             "maneuver": _pct(m["maneuver_accuracy"]), "entry_s": _iqr(m["entry_time_error_s"]),
             "entry_m": _iqr(m["entry_distance_error_m"]), "dice": _iqr(m["overlap_dice"])}
            for label, m in groups]
    return rows + [PAPER_ROW]


COLUMNS = (("label", "visits"), ("n", "n"), ("signage", "signage acc."),
           ("maneuver", "manoeuvre acc."), ("entry_s", "entry time err. s, median [IQR]"),
           ("entry_m", "entry dist. err. m, median [IQR]"), ("dice", "Dice, median [IQR]"))


def table1_markdown(report: dict[str, Any]) -> str:
    head = "| " + " | ".join(title for _k, title in COLUMNS) + " |"
    rule = "|" + "---|" * len(COLUMNS)
    body = ["| " + " | ".join(str(r[k]) for k, _t in COLUMNS) + " |" for r in table1_rows(report)]
    return "\n".join([head, rule, *body]) + "\n"


def table1_png(report: dict[str, Any], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table1_rows(report)
    fig, ax = plt.subplots(figsize=(13, 0.45 * len(rows) + 0.8))
    ax.axis("off")
    table = ax.table(cellText=[[str(r[k]) for k, _t in COLUMNS] for r in rows],
                     colLabels=[t for _k, t in COLUMNS], loc="center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1, 1.3)
    ax.set_title("Table 1: automated estimates against truth")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(report: dict[str, Any], pairs: list[Pair], folder: str | Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "table1.md").write_text(table1_markdown(report))
    return [figure10(pairs, folder / "figure10.png"), folder / "table1.md",
            table1_png(report, folder / "table1.png")]
