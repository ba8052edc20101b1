"""Group differences and trends of a scan metric, with participants (not visits) as the unit.

Visits of one driver are not independent: a driver who scans often does so at every
intersection. So each participant's visits are first averaged, and groups are compared on those
participant means: the difference from a reference group with a bootstrap interval that
resamples participants within each group, a permutation p-value that exchanges participants
between the two groups, and Hedges' g on the participant means. That is a first look a
statistician would accept before fitting a mixed-effects model; it is not one.
"""

from __future__ import annotations

import math
import os

import numpy as np
import polars as pl

from drivelake.cohort.frames import METRICS, ZONES, frame
from drivelake.warehouse import Lake

DEFAULT_REFERENCE = "control"


def _scan_data(data: pl.DataFrame | None, lake: str | os.PathLike | Lake | None, metric: str,
               zone: str) -> pl.DataFrame:
    if zone not in ZONES:
        raise ValueError(f"zone {zone!r}: one of {', '.join(ZONES)}")
    data = frame("visit_scan_metrics", lake) if data is None else data
    if metric not in data.columns:
        raise ValueError(f"metric {metric!r} is not a column; scan metrics: {', '.join(METRICS)}")
    return data.filter(pl.col("zone") == zone) if "zone" in data.columns else data


def _column(by: str) -> str:
    return {"group": "group_label", "participant": "participant_id"}.get(by, by)


def participant_means(data: pl.DataFrame, metric: str, keys: list[str]) -> pl.DataFrame:
    """Per participant (and `keys`): the mean of `metric` over its visits where it was measured,
    and how many visits that is."""
    return (data.filter(pl.col(metric).is_not_null())
            .group_by(["participant_id", *keys])
            .agg(pl.col(metric).mean().alias("mean"), pl.len().alias("n_visits")))


def _hedges_g(a: np.ndarray, b: np.ndarray) -> float | None:
    if a.size < 2 or b.size < 2:
        return None
    pooled = math.sqrt(((a.size - 1) * a.var(ddof=1) + (b.size - 1) * b.var(ddof=1))
                       / (a.size + b.size - 2))
    if pooled == 0:
        return None
    correction = 1 - 3 / (4 * (a.size + b.size) - 9)
    return float((a.mean() - b.mean()) / pooled * correction)


def _bootstrap_diff(a: np.ndarray, b: np.ndarray, rng: np.random.Generator, n_boot: int,
                    confidence: float) -> tuple[float, float]:
    """Interval of mean(a) - mean(b), participants resampled within each group."""
    boot = (a[rng.integers(0, a.size, (n_boot, a.size))].mean(axis=1)
            - b[rng.integers(0, b.size, (n_boot, b.size))].mean(axis=1))
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(boot, [tail, 100 - tail])
    return float(low), float(high)


def _permutation_p(a: np.ndarray, b: np.ndarray, rng: np.random.Generator, n_perm: int) -> float:
    """Two-sided: how often exchanging participants between the groups gives a difference at
    least as large."""
    pooled = np.concatenate([a, b])
    observed = abs(a.mean() - b.mean())
    shuffled = rng.permuted(np.tile(pooled, (n_perm, 1)), axis=1)
    diffs = np.abs(shuffled[:, :a.size].mean(axis=1) - shuffled[:, a.size:].mean(axis=1))
    return float((1 + np.count_nonzero(diffs >= observed - 1e-12)) / (n_perm + 1))


def _compare_level(means: pl.DataFrame, by: str, reference: str, rng: np.random.Generator,
                   n_boot: int, confidence: float) -> list[dict[str, object]]:
    ref = means.filter(pl.col(by) == reference)["mean"].to_numpy()
    rows = []
    for (group,), part in means.group_by([by], maintain_order=True):
        values = part["mean"].to_numpy()
        row: dict[str, object] = {
            by: group, "n_participants": values.size, "n_visits": int(part["n_visits"].sum()),
            "mean": float(values.mean()),
            "sd_between_participants": float(values.std(ddof=1)) if values.size > 1 else None,
            "visit_weighted_mean": float((part["mean"] * part["n_visits"]).sum()
                                         / part["n_visits"].sum()),
            "diff_vs_reference": None, "ci_low": None, "ci_high": None, "hedges_g": None,
            "permutation_p": None}
        if group != reference and ref.size:
            row["diff_vs_reference"] = float(values.mean() - ref.mean())
            row["ci_low"], row["ci_high"] = _bootstrap_diff(values, ref, rng, n_boot, confidence)
            row["hedges_g"] = _hedges_g(values, ref)
            row["permutation_p"] = _permutation_p(values, ref, rng, n_boot)
        rows.append(row)
    return rows


def compare(metric: str, by: str = "group", within: str | None = None, zone: str = "near_entry",
            lake: str | os.PathLike | Lake | None = None, data: pl.DataFrame | None = None,
            reference: str | None = None, n_boot: int = 2000, confidence: float = 0.95,
            seed: int = 0) -> pl.DataFrame:
    """`metric` of visit_scan_metrics in `zone`, compared between the values of `by` (the
    participants' group by default), overall and, with `within` (e.g. "signage"), per value of
    that column too (`within_value` "all" is the overall row).

    One row per group and level: participants and visits behind it, the mean of participant
    means, its spread between participants, the visit-weighted mean, and against `reference`
    (default "control" where there is one, else the first group by name): the difference, its
    bootstrap interval, Hedges' g and a permutation p-value. `data`: a frame of
    visit_scan_metrics already read (else read from `lake`).
    """
    by = _column(by)
    data = _scan_data(data, lake, metric, zone).filter(pl.col(by).is_not_null())
    groups = sorted(data[by].unique().to_list())
    if reference is None:
        reference = DEFAULT_REFERENCE if DEFAULT_REFERENCE in groups else (groups or [None])[0]
    rng = np.random.default_rng(seed)
    levels: list[tuple[str, pl.DataFrame]] = [("all", participant_means(data, metric, [by]))]
    if within:
        within = _column(within)
        per_level = participant_means(data.with_columns(pl.col(within).fill_null("unknown")),
                                      metric, [by, within])
        levels += [(str(value), part.drop(within)) for (value,), part
                   in per_level.sort(within).group_by([within], maintain_order=True)]
    rows = [{"metric": metric, "zone": zone, "within": within, "within_value": value,
             "reference": reference, **row}
            for value, means in levels
            for row in _compare_level(means.sort(by), by, reference, rng, n_boot, confidence)]
    return pl.DataFrame(rows, infer_schema_length=None)


def trend(metric: str, by: str = "participant", zone: str = "near_entry",
          lake: str | os.PathLike | Lake | None = None,
          data: pl.DataFrame | None = None) -> pl.DataFrame:
    """`metric` month by month for each value of `by` (participant or group): the mean over
    the month's measured visits (for a group: the mean of its participants' monthly means), how
    many visits and participants, and the least-squares slope per month over the months seen."""
    by = _column(by)
    data = _scan_data(data, lake, metric, zone).with_columns(
        pl.col("drive_date").dt.strftime("%Y-%m").alias("month"))
    monthly = participant_means(data, metric, sorted({by, "month"} - {"participant_id"}))
    keys = [by, "month"]
    table = (monthly.group_by(keys)
             .agg(pl.col("mean").mean(), pl.col("n_visits").sum(),
                  pl.col("participant_id").n_unique().alias("n_participants"))
             .sort(keys))
    first = table["month"].min() if table.height else None
    table = table.with_columns(
        ((pl.col("month").str.slice(0, 4).cast(pl.Int32) * 12
          + pl.col("month").str.slice(5, 2).cast(pl.Int32))
         - (int(first[:4]) * 12 + int(first[5:]) if first else 0)).alias("month_index"))
    slopes = table.group_by(by).agg(
        (pl.cov("month_index", "mean") / pl.col("month_index").var()).alias("slope_per_month"))
    return table.join(slopes, on=by, how="left").select(
        by, "month", "month_index", "mean", "n_visits", "n_participants",
        "slope_per_month").with_columns(pl.lit(metric).alias("metric"))
