"""The report's plots (matplotlib, no display): one function per figure, each from polars
frames, each saving one PNG and saying so on an empty input rather than failing."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

GROUP_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
MAGNITUDE_BINS_DEG = np.arange(20, 150, 10)
TIMING_BINS_S = np.arange(-8.0, 8.5, 1.0)


def _colours(groups: list[str | None]) -> dict[str | None, str]:
    names = sorted({g for g in groups if g is not None}) + [None]
    return {g: GROUP_COLOURS[i % len(GROUP_COLOURS)] if g else "#7f7f7f"
            for i, g in enumerate(names)}


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _empty(ax: plt.Axes, what: str) -> None:
    ax.text(0.5, 0.5, f"no {what}", ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


def _label(pid: str, group: str | None) -> str:
    return f"{pid}\n({group})" if group else pid


def scans_by_signage_and_maneuver(summary: pl.DataFrame, zone: str, path: Path) -> Path:
    """Bars: scans per visit for each participant, one bar per signage (left panel) and per
    manoeuvre (right), the number of visits behind each bar written above it."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    rows = summary.filter(pl.col("zone") == zone)
    for ax, column, other in ((axes[0], "signage", "maneuver"), (axes[1], "maneuver", "signage")):
        cells = rows.filter((pl.col(column) != "all") & (pl.col(other) == "all")
                            & pl.col("scans_per_visit").is_not_null())
        if cells.is_empty():
            _empty(ax, f"visits with scan metrics by {column}")
            continue
        people = cells.select("participant_id", "group_label").unique().sort("participant_id")
        values = sorted(cells[column].unique().to_list())
        width = 0.8 / len(values)
        for i, value in enumerate(values):
            part = people.join(cells.filter(pl.col(column) == value),
                               on=["participant_id", "group_label"], how="left")
            x = np.arange(people.height) + (i - (len(values) - 1) / 2) * width
            bars = ax.bar(x, part["scans_per_visit"].fill_null(0).to_numpy(), width,
                          label=value)
            for bar, n in zip(bars, part["visits_measured"].to_list(), strict=True):
                if n:
                    ax.annotate(str(n), (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                                ha="center", va="bottom", fontsize=7)
        ax.set_xticks(np.arange(people.height),
                      [_label(p, g) for p, g in people.iter_rows()], fontsize=8)
        ax.set_title(f"by {column}")
        ax.legend(fontsize=8)
    axes[0].set_ylabel(f"scans per visit ({zone}); n visits above bars")
    fig.suptitle("Scans per intersection, per participant")
    return _save(fig, path)


def _group_histograms(ax: plt.Axes, rows: pl.DataFrame, values: pl.Expr, bins: np.ndarray,
                      unit: str, share: bool) -> None:
    """One step histogram per group of `values` (clipped into the outer bins), as a share of
    the group's rows where `share`, else counts."""
    colours = _colours(rows["group_label"].to_list())
    for (group,), part in rows.sort("group_label", nulls_last=True).group_by(
            ["group_label"], maintain_order=True):
        x = part.select(values).to_series().to_numpy()
        ax.hist(np.clip(x, bins[0], bins[-1] - 1e-9), bins, histtype="step", linewidth=2,
                weights=np.full(x.size, 1 / x.size) if share else None, color=colours[group],
                label=f"{group or 'no group'} ({x.size} {unit})")
    ax.legend()


def scan_magnitude(scans: pl.DataFrame, path: Path) -> Path:
    """Histogram of scan peaks |yaw| per group (share of the group's scans)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    if scans.is_empty():
        _empty(ax, "scans")
        return _save(fig, path)
    _group_histograms(ax, scans, pl.col("peak_yaw_deg").abs(), MAGNITUDE_BINS_DEG, "scans",
                      share=True)
    ax.set_xlabel("scan peak |yaw| (deg; the last bin holds wider ones)")
    ax.set_ylabel("share of the group's scans")
    ax.set_title("Distribution of scan magnitude")
    return _save(fig, path)


def first_scan_timing(metrics: pl.DataFrame, zone: str, path: Path) -> Path:
    """Histogram of the first scan's onset relative to entry, per group."""
    fig, ax = plt.subplots(figsize=(7, 4))
    rows = metrics.filter((pl.col("zone") == zone) & pl.col("first_scan_s").is_not_null())
    if rows.is_empty():
        _empty(ax, "visits with a scan")
        return _save(fig, path)
    _group_histograms(ax, rows, pl.col("first_scan_s"), TIMING_BINS_S, "visits", share=False)
    ax.axvline(0, color="k", linewidth=0.8)
    ax.set_xlabel(f"first scan's onset relative to entry (s, {zone}; negative: before)")
    ax.set_ylabel("visits")
    ax.set_title("When the first scan begins")
    return _save(fig, path)


def monthly_trends(trends: pl.DataFrame, path: Path) -> Path:
    """Scans per visit month by month, a line per participant coloured by group."""
    fig, ax = plt.subplots(figsize=(8, 4))
    if trends.is_empty():
        _empty(ax, "months with measured visits")
        return _save(fig, path)
    colours = _colours(trends["group_label"].to_list())
    months = sorted(trends["month"].unique().to_list())
    for (pid, group), part in trends.sort("participant_id", "month").group_by(
            ["participant_id", "group_label"], maintain_order=True):
        ax.plot([months.index(m) for m in part["month"]], part["mean"], marker="o",
                color=colours[group], label=f"{pid} ({group or 'no group'})")
    ax.set_xticks(range(len(months)), months, rotation=45, fontsize=8)
    ax.set_ylabel(f"{trends['metric'][0]} per visit")
    ax.set_title("Monthly trends per participant")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def group_comparison(comparisons: pl.DataFrame, path: Path) -> Path:
    """Per metric: each group's difference from the reference with its bootstrap interval,
    overall and per signage."""
    rows = comparisons.filter(pl.col("diff_vs_reference").is_not_null())
    metrics = rows["metric"].unique(maintain_order=True).to_list() if rows.height else []
    fig, axes = plt.subplots(1, max(len(metrics), 1), figsize=(4 * max(len(metrics), 1), 4),
                             squeeze=False)
    if not metrics:
        _empty(axes[0][0], "two groups to compare")
        return _save(fig, path)
    for ax, metric in zip(axes[0], metrics, strict=True):
        part = rows.filter(pl.col("metric") == metric)
        labels = [f"{g} | {w}" for g, w in part.select("group_label", "within_value").rows()]
        y = np.arange(part.height)
        diff = part["diff_vs_reference"].to_numpy()
        err = np.vstack([diff - part["ci_low"].to_numpy(), part["ci_high"].to_numpy() - diff])
        ax.errorbar(diff, y, xerr=err, fmt="o", capsize=3)
        ax.axvline(0, color="k", linewidth=0.8)
        ax.set_yticks(y, labels, fontsize=8)
        ax.set_ylim(part.height - 0.5, -0.5)  # the overall row ("all") on top
        ax.set_title(f"{metric}: minus {part['reference'][0]}", fontsize=9)
    fig.suptitle("Group differences (participant means, 95% bootstrap interval)")
    return _save(fig, path)


def missing_visits(reasons: pl.DataFrame, path: Path) -> Path:
    """Horizontal bars: how many visits (or zones) were flagged or not measured, and why."""
    fig, ax = plt.subplots(figsize=(8, max(2.5, 0.35 * reasons.height + 1)))
    if reasons.is_empty():
        _empty(ax, "flagged or unmeasured visits")
        return _save(fig, path)
    labels = [f"{w}: {r}" for w, r in reasons.select("where", "reason").rows()]
    ax.barh(np.arange(reasons.height), reasons["visits"].to_numpy())
    ax.set_yticks(np.arange(reasons.height), labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("visits")
    ax.set_title("Visits flagged or not measured, and why")
    return _save(fig, path)
