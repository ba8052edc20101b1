"""`drivelake report`: a static cohort report a PI can open without a server.

One folder: `index.html` with the plots (PNG), a CSV of every table shown, `report.json` of
the figures' numbers, and a note of the lake and parameters the figures came from.
"""

from __future__ import annotations

import datetime as dt
import html
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Final

import polars as pl
from tqdm import tqdm

from drivelake import __version__
from drivelake.cohort import figures
from drivelake.cohort.frames import ZONES, frame
from drivelake.cohort.stats import compare, trend
from drivelake.warehouse import Lake, connect, connection_mode
from drivelake.warehouse.lake import write_bytes_atomic
from drivelake.warehouse.schemas import TABLES

# the visit metrics compared between groups, in the order shown
COMPARED: Final = ("scans", "max_deg", "first_scan_s", "beyond_threshold_s")


def _provenance(lake: Lake, con, zone: str) -> dict[str, object]:
    """Which lake, code and parameters the figures came from."""
    mode, reason = connection_mode(con)
    manifest = lake.root / "derived" / "_manifest.json"
    runs = con.sql("""SELECT step, max(code_version) AS code_version, count(*) AS runs,
                             CAST(max(started_utc) AS VARCHAR) AS last_started_utc
                      FROM runs WHERE status = 'ok' GROUP BY step ORDER BY step""").pl()
    return {"lake": str(lake.root.resolve()), "drivelake_version": __version__,
            "generated_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "zone": zone, "connection": mode, "connection_note": reason,
            "derived_manifest": json.loads(manifest.read_text()).get("sql")
            if manifest.exists() else None,
            "table_versions": {name: t.version for name, t in TABLES.items()},
            "processor_runs": runs.to_dicts(),
            "params": con.sql("SELECT name, value, unit, source FROM params ORDER BY name")
            .pl().to_dicts()}


def _reasons(visits: pl.DataFrame, metrics: pl.DataFrame, zone: str) -> pl.DataFrame:
    """Visits flagged (visit_summary.reason) and zones not measured (metrics_missing)."""
    flagged = (visits.filter(pl.col("reason").is_not_null()).group_by("reason").len("visits")
               .with_columns(pl.lit("visit").alias("where")))
    unmeasured = (metrics.filter((pl.col("zone") == zone) & pl.col("metrics_missing").is_not_null())
                  .group_by(pl.col("metrics_missing").alias("reason")).len("visits")
                  .with_columns(pl.lit(f"scan metrics ({zone})").alias("where")))
    return pl.concat([flagged, unmeasured]).select("where", "reason", "visits").sort(
        "where", "visits", descending=[False, True])


def _html_table(data: pl.DataFrame, limit: int = 40) -> str:
    def cell(value: object) -> str:
        text = f"{value:.3g}" if isinstance(value, float) else ("" if value is None else value)
        return f"<td>{html.escape(str(text))}</td>"

    head = "".join(f"<th>{html.escape(c)}</th>" for c in data.columns)
    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>"
                   for row in data.head(limit).iter_rows())
    more = f"<p>{data.height - limit} more rows in the CSV.</p>" if data.height > limit else ""
    return f"<table><tr>{head}</tr>{body}</table>{more}"


_STYLE: Final = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
                 "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;"
                 "padding:2px 6px;text-align:right}img{max-width:100%}"
                 ".note{font-size:12px;color:#444}")


def _page(sections: list[tuple[str, str, str | None, str | None]], prov: dict[str, object],
          counts: dict[str, int]) -> str:
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>drivelake cohort report"
             f"</title><style>{_STYLE}</style></head><body><h1>Cohort scanning report</h1>",
             f"<p>{counts['participants']} participants, {counts['drives']} drives, "
             f"{counts['visits']} visits ({counts['visits_measured']} with scan metrics in the "
             f"{html.escape(str(prov['zone']))} zone). Groups are compared on participant means; "
             "intervals are 95% bootstrap intervals over participants.</p>"]
    for title, text, image, table_html in sections:
        parts.append(f"<h2>{html.escape(title)}</h2><p>{text}</p>")
        if image:
            parts.append(f"<img src='{html.escape(image)}' alt='{html.escape(title)}'>")
        if table_html:
            parts.append(table_html)
    params = ", ".join(f"{p['name']}={p['value']:g}" for p in prov["params"])  # type: ignore
    parts.append(f"<h2>Where these figures came from</h2><p class='note'>Lake "
                 f"{html.escape(str(prov['lake']))}, drivelake {prov['drivelake_version']}, "
                 f"generated {prov['generated_utc']}, views {prov['connection']}"
                 f" (derived SQL {prov['derived_manifest']}). Parameters: "
                 f"{html.escape(params)}. Full detail in report.json.</p></body></html>")
    return "".join(parts)


def build_report(lake: str | os.PathLike | Lake | None, out: str | os.PathLike,
                 zone: str = "near_entry", progress: bool = True, n_boot: int = 2000,
                 echo: Callable[[str], None] = print) -> Path:
    """Write the report under `out`; returns the path of index.html."""
    if zone not in ZONES:
        raise ValueError(f"--zone {zone}: one of {', '.join(ZONES)}")
    lake = lake if isinstance(lake, Lake) else Lake(lake)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=8, desc="report", unit="step", disable=not progress)

    def step(what: str) -> None:
        bar.set_postfix_str(what)
        bar.update()

    con = connect(lake)
    metrics = frame("visit_scan_metrics", con=con)
    summary = frame("participant_scan_summary", con=con)
    visits = frame("visit_summary", con=con)
    scans = con.sql("""SELECT v.participant_id, s.* FROM visit_scans s
                       JOIN visits v USING (visit_id)
                       JOIN visit_scan_metrics m ON m.visit_id = s.visit_id AND m.zone = ?
                        AND m.metrics_missing IS NULL
                       WHERE CASE ? WHEN 'approach' THEN s.in_approach
                                    WHEN 'inside' THEN s.in_bounds ELSE s.near_entry END""",
                    params=[zone, zone]).pl().join(
        summary.select("participant_id", "group_label").unique(), on="participant_id",
        how="left")
    step("read the marts")
    comparisons = pl.concat([compare(m, within="signage", zone=zone, data=metrics, n_boot=n_boot)
                             for m in COMPARED], how="diagonal_relaxed")
    step("group comparisons")
    trends = trend("scans", zone=zone, data=metrics).join(
        summary.select("participant_id", "group_label").unique(), on="participant_id",
        how="left")
    step("monthly trends")
    reasons = _reasons(visits, metrics, zone)
    tables = {"participant_scan_summary": summary, "group_comparison": comparisons,
              "monthly_trends": trends, "visits_missing": reasons,
              "visit_scan_metrics": metrics, "scans": scans}
    for name, table in tables.items():
        table.write_csv(out / f"{name}.csv")
    step("tables")
    plots = {
        "scans_by_signage_maneuver.png": lambda p: figures.scans_by_signage_and_maneuver(
            summary, zone, p),
        "scan_magnitude.png": lambda p: figures.scan_magnitude(scans, p),
        "first_scan_timing.png": lambda p: figures.first_scan_timing(metrics, zone, p),
        "monthly_trends.png": lambda p: figures.monthly_trends(trends, p),
        "group_comparison.png": lambda p: figures.group_comparison(comparisons, p),
        "visits_missing.png": lambda p: figures.missing_visits(reasons, p),
    }
    for name, draw in plots.items():
        draw(out / name)
    step("plots")
    prov = _provenance(lake, con, zone)
    zone_rows = metrics.filter(pl.col("zone") == zone)
    counts = {"participants": visits["participant_id"].n_unique(),
              "drives": con.execute("SELECT count(*) FROM drives").fetchall()[0][0],
              "visits": visits.height,
              "visits_measured": zone_rows.filter(pl.col("scans").is_not_null()).height}
    step("provenance")
    overall = comparisons.filter(pl.col("within_value") == "all")
    sections = [
        ("Scans per intersection", "Mean scans per visit by signage and by manoeuvre; the "
         "number above a bar is the visits it stands on. <a href='participant_scan_summary.csv'>"
         "CSV</a>", "scans_by_signage_maneuver.png", None),
        ("Scan magnitude", "Peak |yaw| of every scan in the zone, as a share of the group's "
         "scans. <a href='scans.csv'>CSV</a>", "scan_magnitude.png", None),
        ("First-scan timing", "Onset of the visit's first scan relative to entry. "
         "<a href='visit_scan_metrics.csv'>CSV</a>", "first_scan_timing.png", None),
        ("Monthly trends", "Scans per visit, month by month, per participant, with each "
         "participant's slope in the CSV. <a href='monthly_trends.csv'>CSV</a>",
         "monthly_trends.png", None),
        ("Group comparison", "Differences of participant means from the reference group, "
         "with bootstrap intervals, Hedges' g and permutation p-values (a first look, not a "
         "mixed-effects model). <a href='group_comparison.csv'>CSV</a>", "group_comparison.png",
         _html_table(overall.drop("zone", "within", "within_value"))),
        ("Visits flagged or missing", "Why visits have no scan metrics. "
         "<a href='visits_missing.csv'>CSV</a>", "visits_missing.png", _html_table(reasons)),
    ]
    index = out / "index.html"
    write_bytes_atomic(index, _page(sections, prov, counts).encode())
    report = {"provenance": prov, "counts": counts,
              "figures": {name: str(out / name) for name in plots},
              "tables": {name: f"{name}.csv" for name in tables},
              "group_comparison": overall.to_dicts(),
              "visits_missing": reasons.to_dicts()}
    write_bytes_atomic(out / "report.json",
                       json.dumps(report, indent=1, default=str).encode())
    step("page")
    bar.close()
    echo(f"wrote {index} ({len(plots)} plots, {len(tables)} tables, report.json)")
    return index
