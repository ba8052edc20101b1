"""A simulated cohort's scan metrics from the simulator's truth, beside the lake's.

`truth_scan_metrics` computes visit_scan_metrics' measures from `truth/visits`, `truth/scans`
and the true head yaw of `truth/frames`, with the same zones and rules as the SQL (approach:
the peak within approach_zone_m of travel before entry; inside: entry to exit; near entry:
+-entry_window_s), so the lake's figures can be checked visit by visit and group by group.
"""

from __future__ import annotations

import os
from pathlib import Path

import polars as pl

from drivelake.cohort import compare
from drivelake.cohort.frames import frame
from drivelake.ingest.participants import read_participants
from drivelake.warehouse import Lake, connect
from drivelake.warehouse.params import load_params, params_file

KEYS = ["participant_id", "drive_id", "mark_id"]


def _params(lake: Lake) -> dict[str, float]:
    return {p.name: p.value for p in load_params(params_file(lake.root))}


def _zone_flags(rows: pl.DataFrame, frame_col: str, dist_col: str, fps: float,
                p: dict[str, float]) -> pl.DataFrame:
    """Rows joined to their visit, with a row per zone they fall in."""
    at = pl.col(frame_col)
    flags = {
        "approach": (pl.col(dist_col) >= pl.col("entry_dist_m") - p["approach_zone_m"])
        & (pl.col(dist_col) < pl.col("entry_dist_m")),
        "inside": (at >= pl.col("entry_frame")) & (at <= pl.col("exit_frame")),
        "near_entry": (at - pl.col("entry_frame")).abs() <= p["entry_window_s"] * fps,
    }
    return pl.concat([rows.filter(cond).with_columns(pl.lit(zone).alias("zone"))
                      for zone, cond in flags.items()])


def truth_scan_metrics(truth_dir: str | os.PathLike, lake: Lake, fps: float) -> pl.DataFrame:
    """Per true visit with an entry and exit and per zone: scans (by side), the widest, the
    first's onset relative to entry, and the time beyond the scan threshold, from the truth.
    The participants' groups come from the cohort's participants.csv where there is one."""
    truth = Path(truth_dir)
    p = _params(lake)
    visits = (pl.read_parquet(truth / "visits.parquet")
              .filter(pl.col("entry_frame").is_not_null() & pl.col("exit_frame").is_not_null())
              .select(*KEYS, "signage", "maneuver", "entry_frame", "exit_frame", "entry_dist_m"))
    cabin = (pl.read_parquet(truth / "frames.parquet").filter(pl.col("camera") == "cabin")
             .select("participant_id", "drive_id", "frame", "yaw_deg", "odometer_m"))
    scans = (pl.read_parquet(truth / "scans.parquet")
             .drop("mark_id")
             .join(cabin.select("participant_id", "drive_id", pl.col("frame").alias("peak_frame"),
                                pl.col("odometer_m").alias("peak_dist_m")),
                   on=["participant_id", "drive_id", "peak_frame"]))
    drive_keys = ["participant_id", "drive_id"]
    zoned_scans = _zone_flags(visits.join(scans, on=drive_keys), "peak_frame", "peak_dist_m",
                              fps, p)
    per_scan = zoned_scans.group_by([*KEYS, "zone"]).agg(
        pl.len().alias("scans"),
        (pl.col("direction") == "left").sum().alias("scans_left"),
        (pl.col("direction") == "right").sum().alias("scans_right"),
        pl.col("peak_yaw_deg").abs().max().alias("max_deg"),
        ((pl.col("start_frame").min() - pl.col("entry_frame").first()) / fps)
        .alias("first_scan_s"))
    beyond = _zone_flags(visits.join(cabin, on=drive_keys), "frame", "odometer_m", fps, p)
    per_frame = beyond.group_by([*KEYS, "zone"]).agg(
        ((pl.col("yaw_deg").abs() > p["scan_yaw_threshold_deg"]).sum() / fps)
        .alias("beyond_threshold_s"))
    zones = visits.join(pl.DataFrame({"zone": ["approach", "inside", "near_entry"]}),
                        how="cross")
    out = (zones.join(per_scan, on=[*KEYS, "zone"], how="left")
           .join(per_frame, on=[*KEYS, "zone"], how="left")
           .with_columns(pl.col("scans", "scans_left", "scans_right").fill_null(0),
                         pl.col("beyond_threshold_s").fill_null(0.0)))
    members = truth.parent / "participants.csv"
    if members.exists():
        groups = pl.DataFrame(read_participants(members)).select("participant_id",
                                                                 "group_label")
        out = out.join(groups, on="participant_id", how="left")
    return out


def cohort_agreement(lake: str | os.PathLike | Lake, truth_dir: str | os.PathLike,
                     metric: str = "scans", zone: str = "near_entry") -> dict[str, object]:
    """The lake's group comparison of `metric` beside the truth's (on the drives the truth
    covers), and the lake's error per visit on the visits both have (by drive and mark)."""
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    con = connect(lake)
    fps = con.execute("SELECT median(cabin_fps) FROM drives").fetchall()[0][0]
    truth = truth_scan_metrics(truth_dir, lake, fps)
    simulated = pl.read_parquet(Path(truth_dir) / "drives.parquet")["drive_id"].to_list()
    measured = frame("visit_scan_metrics", con=con).filter(pl.col("drive_id").is_in(simulated))
    sides = {"lake": compare(metric, zone=zone, data=measured),
             "truth": compare(metric, zone=zone, data=truth)}
    groups = {name: table.filter(pl.col("within_value") == "all")
              .select("group_label", "n_participants", "n_visits", "mean",
                      "diff_vs_reference", "ci_low", "ci_high").to_dicts()
              for name, table in sides.items()}
    paired = (truth.filter(pl.col("zone") == zone).select(*KEYS, pl.col(metric).alias("truth"))
              .join(measured.filter(pl.col("zone") == zone)
                    .select(*KEYS, pl.col(metric).alias("lake")), on=KEYS, how="left"))
    with_lake = paired.filter(pl.col("lake").is_not_null())
    return {"metric": metric, "zone": zone, "groups": groups,
            "visits_truth": paired.height, "visits_measured": with_lake.height,
            "mean_abs_error": (with_lake["lake"] - with_lake["truth"]).abs().mean()
            if with_lake.height else None,
            "mean_error": (with_lake["lake"] - with_lake["truth"]).mean()
            if with_lake.height else None}
