"""Group comparison and trends on hand-made visit metrics with exact answers."""

from __future__ import annotations

import datetime as dt
import math

import polars as pl
import pytest

from drivelake.cohort import compare, participant_means, trend


def _visits(rows: list[tuple[str, str, str, float | None]], zone: str = "near_entry",
            day: dt.date = dt.date(2026, 5, 4)) -> pl.DataFrame:
    return pl.DataFrame({"participant_id": [r[0] for r in rows],
                         "group_label": [r[1] for r in rows],
                         "signage": [r[2] for r in rows], "scans": [r[3] for r in rows],
                         "zone": [zone] * len(rows), "drive_date": [day] * len(rows)})


# control: P1 scans 1 at three visits (and one visit not measured), P2 3; vfl: P3 4, 4; P4 6
VISITS = _visits([("P1", "control", "stop_sign", 1.0), ("P1", "control", "stop_sign", 1.0),
                  ("P1", "control", "traffic_light", 1.0), ("P1", "control", "stop_sign", None),
                  ("P2", "control", "traffic_light", 3.0),
                  ("P3", "vfl", "stop_sign", 4.0), ("P3", "vfl", "traffic_light", 4.0),
                  ("P4", "vfl", "traffic_light", 6.0)])


def test_participants_are_the_unit_not_visits():
    means = participant_means(VISITS, "scans", []).sort("participant_id")
    assert means.rows() == [("P1", 1.0, 3), ("P2", 3.0, 1), ("P3", 4.0, 2), ("P4", 6.0, 1)]
    rows = {r["group_label"]: r for r in compare("scans", data=VISITS).to_dicts()}
    control, vfl = rows["control"], rows["vfl"]
    assert (control["n_participants"], control["n_visits"]) == (2, 4)
    assert control["mean"] == 2.0 and control["visit_weighted_mean"] == 1.5
    assert control["diff_vs_reference"] is None and control["reference"] == "control"
    assert vfl["mean"] == 5.0 and vfl["diff_vs_reference"] == 3.0
    assert vfl["sd_between_participants"] == pytest.approx(math.sqrt(2))
    assert 1.0 <= vfl["ci_low"] <= 3.0 <= vfl["ci_high"] <= 5.0  # every resample lies in [1, 5]
    assert vfl["hedges_g"] == pytest.approx(3 / math.sqrt(2) * (1 - 3 / 7))
    # 2 of the 6 ways to split four participants in two pairs differ by 3 or more
    assert vfl["permutation_p"] == pytest.approx(1 / 3, abs=0.04)


def test_within_a_column_each_value_is_compared_on_its_own_visits():
    table = compare("scans", within="signage", data=VISITS)
    stop = {r["group_label"]: r for r in table.filter(pl.col("within_value") == "stop_sign")
            .to_dicts()}
    assert stop["control"]["mean"] == 1.0 and stop["control"]["n_participants"] == 1
    assert stop["vfl"]["diff_vs_reference"] == 3.0
    assert stop["vfl"]["ci_low"] == stop["vfl"]["ci_high"] == 3.0  # one participant each
    assert stop["vfl"]["hedges_g"] is None  # no spread to scale by
    assert set(table["within_value"]) == {"all", "stop_sign", "traffic_light"}


def test_an_unknown_metric_or_zone_is_named():
    with pytest.raises(ValueError, match="metric 'scan_count'"):
        compare("scan_count", data=VISITS)
    with pytest.raises(ValueError, match="zone 'exit'"):
        compare("scans", zone="exit", data=VISITS)


def test_trend_per_participant_month_by_month_with_its_slope():
    months = pl.concat([_visits([("P1", "control", "stop_sign", float(k + 1)),
                                 ("P2", "vfl", "stop_sign", 2.0)], day=dt.date(2026, 5 + k, 1))
                        for k in range(3)])
    table = trend("scans", data=months).sort("participant_id", "month")
    assert table.filter(pl.col("participant_id") == "P1").select(
        "month", "month_index", "mean", "slope_per_month").rows() == [
        ("2026-05", 0, 1.0, 1.0), ("2026-06", 1, 2.0, 1.0), ("2026-07", 2, 3.0, 1.0)]
    assert set(table.filter(pl.col("participant_id") == "P2")["slope_per_month"]) == {0.0}
    groups = trend("scans", by="group", data=months)
    assert groups.filter(pl.col("group_label") == "control")["mean"].to_list() == [1.0, 2.0, 3.0]
