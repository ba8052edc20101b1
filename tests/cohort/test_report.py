"""`drivelake report` on a small hand-built lake: every plot exists and is referenced."""

from __future__ import annotations

import json
import re

import polars as pl
import pyarrow as pa

from drivelake.cli import main
from tests.sql.test_scan_metrics import SCANS, _stop_sign_visit


def test_the_report_writes_every_plot_table_and_the_figures_provenance(tmp_path, capsys):
    lake = _stop_sign_visit(tmp_path / "lake", SCANS)
    lake.write_batch("participants", pa.Table.from_pylist(
        [{"participant_id": "P01", "group_label": "vfl", "field_loss_side": "left"}]),
        "participants")
    out = tmp_path / "report"
    assert main(["report", "--lake", str(lake.root), "--out", str(out), "--quiet"]) == 0
    page = (out / "index.html").read_text()
    images = re.findall(r"<img src='([^']+)'", page)
    assert len(images) == 6
    for name in images:
        assert (out / name).stat().st_size > 5000, name  # a drawn PNG, not an empty file
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    links = set(re.findall(r"href='([^']+\.csv)'", page))
    report = json.loads((out / "report.json").read_text())
    assert links <= set(report["tables"].values())
    for name in report["tables"].values():
        assert (out / name).exists(), name
    near = pl.read_csv(out / "participant_scan_summary.csv").filter(
        (pl.col("zone") == "near_entry") & (pl.col("signage") == "all")
        & (pl.col("maneuver") == "all"))
    assert near.select("group_label", "scans_per_visit", "visits_measured").rows() == [
        ("vfl", 2.0, 1)]
    assert report["counts"] == {"participants": 1, "drives": 1, "visits": 1,
                                "visits_measured": 1}
    prov = report["provenance"]
    assert {p["name"] for p in prov["params"]} >= {"scan_yaw_threshold_deg", "approach_zone_m"}
    assert prov["table_versions"]["participants"] == 1 and prov["zone"] == "near_entry"
    assert "wrote" in capsys.readouterr().out


def test_the_report_names_a_missing_lake(tmp_path, capsys):
    assert main(["report", "--lake", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 1
    assert "none" in capsys.readouterr().err
