"""Home zones: a drive that starts in a zone keeps no position inside it in any table, view,
export or recording; a mark inside a zone gets no visit; bad zone files are one line each."""

from __future__ import annotations

import json
import shutil

import geopandas as gpd
import numpy as np
import polars as pl
import pyogrio
import pytest
import rerun.chunk as rrc
import shapely

from drivelake.cli import main
from drivelake.ingest.pipeline import ingest
from drivelake.ingest.privacy import ZoneError, private_fixes, read_zones
from drivelake.maps.home_zones import ends_from_source, suggest_zones
from drivelake.warehouse import Lake, connect, geo


def _circle_file(path, lon, lat, radius_m, **props):
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"radius_m": radius_m, **props},
        "geometry": {"type": "Point", "coordinates": [lon, lat]}}]}))
    return path


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """One simulated 30 s drive passing one intersection ~105 m from its start; a 50 m home
    zone round its first fix, named in the lake's params.toml."""
    from drivelake.ingest.marks import import_marks
    from drivelake.sim.cohort import simulate

    src = tmp_path_factory.mktemp("src")
    simulate(src, participants=1, drives=1, seed=3, size=(640, 360), fps=15.0, duration_s=30.0)
    first = pl.read_parquet(src / "truth" / "waypoints.parquet").row(0, named=True)
    zones = _circle_file(src / "zones.geojson", first["lon"], first["lat"], 50.0,
                         zone_id="home")
    lake = Lake(tmp_path_factory.mktemp("lake"))
    (lake.root / "params.toml").write_text(f'[privacy]\nzones = "{zones}"\n')
    report = ingest(src, lake, progress=False, echo=lambda _l: None)
    assert report.ingested and not report.failed, report
    with lake.writer():
        import_marks(src / "marks.csv", lake)
    return src, lake, read_zones(zones).frame.geometry.iloc[0]


def _inside(zone, lon, lat) -> np.ndarray:
    keep = ~(np.isnan(np.asarray(lon, float)) | np.isnan(np.asarray(lat, float)))
    return shapely.contains_xy(zone, np.asarray(lon, float)[keep], np.asarray(lat, float)[keep])


def test_no_position_inside_the_zone_in_any_table_or_view(study):
    _, lake, zone = study
    con = connect(lake)
    private = con.sql("SELECT count(*), count(lat_deg) FROM waypoints "
                      "WHERE flag = 'private'").fetchall()[0]
    assert private[0] >= 2 and private[1] == 0  # kept as rows, without position
    for view in ("waypoints", "stg_fixes", "int_track", "frame_positions"):
        rows = con.sql(f"SELECT lon_deg, lat_deg FROM {view} WHERE lat_deg IS NOT NULL").pl()
        assert rows.height and not _inside(zone, rows["lon_deg"], rows["lat_deg"]).any(), view
    first = con.sql("SELECT lat_deg FROM frame_positions ORDER BY frame LIMIT 1").fetchall()
    assert first == [(None,)]  # the drive starts in the zone: its first frames have no position
    assert con.sql("SELECT count(*) FROM visits WHERE reason IS NULL").fetchall() == [(1,)]


def test_exports_and_recordings_hold_nothing_inside_the_zone(study, tmp_path):
    _, lake, zone = study
    out = tmp_path / "study.gpkg"
    assert main(["export", "geo", "--lake", str(lake.root), "--out", str(out)]) == 0
    layers = {name: kind for name, kind in pyogrio.list_layers(out)}
    assert layers == {"tracks": "MultiLineString", "fixes": "Point", "marks": "Point",
                      "visits": "Point", "bounds": "Point"}
    expected = {name: len(frame) for name, frame in geo.layers(lake).items()}
    for name in layers:
        frame = gpd.read_file(out, layer=name)
        assert frame.crs.to_epsg() == 4326 and len(frame) == expected[name], name
        if name != "marks":  # marks are the study's map, not where anyone was
            assert not frame.intersects(zone).any(), name
    assert expected["tracks"] == 1 and expected["visits"] == 1
    assert (tmp_path / "study_maps" / "P01.png").stat().st_size > 10_000
    folder = tmp_path / "geo"
    assert main(["export", "geo", "--lake", str(lake.root), "--out", str(folder)]) == 0
    assert len(gpd.read_parquet(folder / "fixes.parquet")) == expected["fixes"]
    [(drive_id,)] = connect(lake).sql("SELECT drive_id FROM drives").fetchall()
    rrd = tmp_path / "drive.rrd"
    assert main(["view", "--drive", drive_id, "--lake", str(lake.root), "--out", str(rrd)]) == 0
    points = []
    for chunk in rrc.RrdReader(rrd).stream():
        if chunk.entity_path.startswith("/map"):
            for column in chunk.to_record_batch().columns:
                flat = pl.Series(column.to_pylist()).explode().explode()
                if flat.dtype == pl.Float64 and flat.len() % 2 == 0:
                    points += flat.to_numpy().reshape(-1, 2).tolist()
    lat_lon = np.array(points)
    assert len(lat_lon) > 3 and not _inside(zone, lat_lon[:, 1], lat_lon[:, 0]).any()


def test_a_mark_inside_a_zone_gets_no_visit(study, tmp_path):
    src, lake, _ = study
    copy = Lake(tmp_path / "lake")
    shutil.copytree(lake.root, copy.root)
    mark = pl.read_parquet(src / "truth" / "marks.parquet").row(0, named=True)
    zones = _circle_file(tmp_path / "work.geojson", mark["lon"], mark["lat"], 30.0)
    profile = src / "P01" / "profile.toml"
    text = profile.read_text()
    try:
        profile.write_text(text + f'\n[privacy]\nzones = "{zones}"\n')
        report = ingest(src, copy, progress=False, echo=lambda _l: None)
    finally:
        profile.write_text(text)
    assert report.ingested, report  # the zones changed: the drive was ingested again
    con = connect(copy)
    assert con.sql("SELECT * FROM int_private_marks").fetchall() == [("P01", mark["mark_id"])]
    assert con.sql("SELECT count(*) FROM visits").fetchall() == [(0,)]


def test_privacy_suggest_finds_the_trip_ends(study, tmp_path, capsys):
    src, _, zone = study
    ends, problems = ends_from_source(src)
    assert ends.height == 2 and not problems
    zones = suggest_zones(ends, radius_m=200.0, min_ends=2)
    assert list(zones["participant_id"]) == ["P01"] and zones["trip_ends"].iloc[0] == 2
    out = tmp_path / "zones.geojson"
    assert main(["privacy", "suggest", str(src), "--out", str(out)]) == 0
    assert "1 zone(s)" in capsys.readouterr().out
    suggested = read_zones(out).frame.geometry.iloc[0]
    assert suggested.contains(zone.centroid)
    assert len(suggest_zones(ends, radius_m=50.0, min_ends=2)) == 0  # ends ~300 m apart


def test_private_fixes_mask_inside_and_lines_across():
    square = gpd.GeoDataFrame({"participant_id": [None], "zone_id": ["z"]},
                              geometry=[shapely.box(0.0, 0.0, 1.0, 1.0)], crs=4326)
    lon = np.array([-2.0, -1.5, 0.5, 2.0, 3.0, 0.5, 4.0, 5.0])
    lat = np.array([0.5, 0.5, 0.5, 0.5, 3.0, 3.0, 3.0, 3.0])
    # 2 is inside; 1-2 and 2-3 reach it; 4-5-6 pass above the box
    assert private_fixes(lat, lon, square).tolist() == [False, True, True, True, False, False,
                                                         False, False]
    lon2, lat2 = np.array([-1.0, 2.0]), np.array([0.5, 0.5])  # a line straight through it
    assert private_fixes(lat2, lon2, square).tolist() == [True, True]


@pytest.mark.parametrize(("content", "says"), [
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, '
     '"geometry": {"type": "Polygon", "coordinates": [[[0,0],[1,1],[1,0],[0,1],[0,0]]]}}]}',
     "invalid polygon"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, '
     '"geometry": {"type": "Point", "coordinates": [0, 0]}}]}', "radius_m"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, '
     '"geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]}', "not a zone"),
    ('{"type": "FeatureCollection", "features": []}', "no zones"),
    ("this is not json", "not a readable"),
])
def test_bad_zone_files_name_the_file(tmp_path, content, says):
    path = tmp_path / "zones.geojson"
    path.write_text(content)
    with pytest.raises(ZoneError, match=says) as info:
        read_zones(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_broken_zone_file_stops_ingest_and_keeps_the_lake(study, tmp_path):
    src, lake, _ = study
    copy = Lake(tmp_path / "lake")
    shutil.copytree(lake.root, copy.root)
    before = connect(copy).sql("SELECT count(*) FROM waypoints").fetchall()
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", '
                   '"properties": {}, "geometry": {"type": "Point", "coordinates": [0, 0]}}]}')
    (copy.root / "params.toml").write_text(f'[privacy]\nzones = "{bad}"\n')
    lines: list[str] = []
    report = ingest(src, copy, progress=False, echo=lines.append, force=True)
    assert not report.ingested and len(report.failed) == 1
    assert str(bad) in report.failed[0] and "nothing ingested" in report.failed[0]
    assert connect(copy).sql("SELECT count(*) FROM waypoints").fetchall() == before


def test_a_profile_privacy_section_is_checked_by_the_profile_parser(tmp_path):
    from drivelake.ingest.profile import ProfileError, parse_profile

    base = 'time_zone = "UTC"\n[clock]\nsource = "log"\n'
    profile = parse_profile(base + '[privacy]\nzones = "home.geojson"\n', tmp_path / "p.toml")
    assert profile.zones_file == str((tmp_path / "home.geojson").resolve())
    for section, key in (('[privacy]\nzones = 3\n', "privacy.zones"),
                         ('[privacy]\nzone = "a.geojson"\n', "privacy.zone")):
        with pytest.raises(ProfileError, match=rf"p.toml: \[{key}\]"):
            parse_profile(base + section, tmp_path / "p.toml")
