"""`mark propose` on a hand-made OSM network with known junctions, and on Kings County."""

from __future__ import annotations

import math
from pathlib import Path

import geopandas as gpd
import numpy as np
import polars as pl
import pytest

from drivelake.maps.osm import OsmError
from drivelake.maps.propose import propose_marks, write_marks
from tests.conftest import REALDATA, need_real

LAT0, LON0 = 45.0, -64.0
M_LAT = 1 / 111_132.0
M_LON = 1 / (111_320.0 * math.cos(math.radians(LAT0)))


class OsmBuilder:
    """Nodes placed in metres east/north of an origin; ways of them; written as .osm XML."""

    def __init__(self, lat0: float = LAT0, lon0: float = LON0):
        self.lat0, self.lon0 = lat0, lon0
        self.m_lon = 1 / (111_320.0 * math.cos(math.radians(lat0)))
        self.nodes: dict[tuple[float, float], int] = {}
        self.tags: dict[int, dict[str, str]] = {}
        self.ways: list[tuple[list[int], dict[str, str]]] = []

    def node(self, x: float, y: float, **tags: str) -> int:
        key = (round(x, 3), round(y, 3))
        if key not in self.nodes:
            self.nodes[key] = 1000 + len(self.nodes)
        if tags:
            self.tags[self.nodes[key]] = tags
        return self.nodes[key]

    def way(self, points: list[tuple[float, float]], **tags: str) -> None:
        self.ways.append(([self.node(x, y) for x, y in points], tags))

    def write(self, path: Path) -> Path:
        lines = ["<?xml version='1.0' encoding='UTF-8'?>", "<osm version='0.6'>"]
        for (x, y), nid in sorted(self.nodes.items(), key=lambda kv: kv[1]):
            tags = "".join(f"<tag k='{k}' v='{v}'/>" for k, v in self.tags.get(nid, {}).items())
            lines.append(f"<node id='{nid}' version='1' lat='{self.lat0 + y * M_LAT:.8f}' "
                         f"lon='{self.lon0 + x * self.m_lon:.8f}'>{tags}</node>")
        for w, (refs, tags) in enumerate(self.ways):
            body = "".join(f"<nd ref='{r}'/>" for r in refs)
            body += "".join(f"<tag k='{k}' v='{v}'/>" for k, v in tags.items())
            lines.append(f"<way id='{500 + w}' version='1'>{body}</way>")
        lines.append("</osm>")
        path.write_text("\n".join(lines))
        return path


def _network(tmp_path) -> tuple[Path, dict[str, int]]:
    b = OsmBuilder()
    ids = {"four_way": b.node(0, 0), "tee": b.node(500, 0), "dual_w": b.node(994, 0),
           "dual_e": b.node(1006, 0)}
    b.node(10, 2, highway="traffic_signals")
    main = [(-200, 0), (-40, 0), (0, 0), (300, 0), (500, 0), (994, 0), (1006, 0), (1980, 0)]
    b.way(main, highway="primary", name="Main St")
    b.way([(0, -200), (0, -40), (0, 0), (0, 200)], highway="residential", name="Oak Ave")
    b.way([(-40, 0), (-30, -20), (0, -40)], highway="primary_link")  # a slip lane: folded in
    ids["slip_w"], ids["slip_s"] = b.node(-40, 0), b.node(0, -40)
    # a bridge over Main St by the T: its own T 19 m away, joined to nothing there
    b.way([(515, -150), (515, 12), (515, 150)], highway="tertiary", bridge="yes")
    b.way([(515, 12), (600, 12)], highway="residential")
    ids["bridge_tee"] = b.node(515, 12)
    b.way([(500, 0), (500, 200)], highway="residential", name="Elm St")
    b.way([(300, 0), (300, -100)], highway="service")  # a driveway: not a junction
    b.way([(994, -200), (994, 0), (994, 200)], highway="trunk", oneway="yes", name="Ring Rd")
    b.way([(1006, 200), (1006, 0), (1006, -200)], highway="trunk", oneway="yes", name="Ring Rd")
    ring = [(2000 + 20 * math.cos(a), 20 * math.sin(a))
            for a in np.radians([180, 225, 270, 315, 0, 45, 90, 135])]
    b.way([*ring, ring[0]], highway="primary", junction="roundabout")
    ids["roundabout"] = b.node(*ring[0])
    b.way([(2000, -200), ring[2]], highway="secondary", name="South Rd")
    b.way([ring[4], (2200, 0)], highway="primary", name="East Rd")
    b.way([(0, 1000), (500, 1000), (1000, 1000)], highway="motorway")
    b.way([(500, 1000), (700, 1010)], highway="motorway_link")  # a ramp: no intersection
    b.way([(5000, 4800), (5000, 5000), (5000, 5200)], highway="residential")
    b.way([(4800, 5000), (5000, 5000), (5200, 5000)], highway="residential")
    ids["far"] = b.node(5000, 5000)
    return b.write(tmp_path / "town.osm"), ids


def _track(drive: str, points: list[tuple[float, float]]) -> pl.DataFrame:
    xy = np.concatenate([np.linspace(a, b, 200) for a, b in zip(points[:-1], points[1:],
                                                                 strict=True)])
    return pl.DataFrame({"participant_id": "P01", "drive_id": drive,
                         "lon_deg": LON0 + xy[:, 0] * M_LON, "lat_deg": LAT0 + xy[:, 1] * M_LAT})


TRACKS = pl.concat([_track("d1", [(-200, 3), (2170, 3)]), _track("d2", [(3, -200), (3, 200)])])


def test_junctions_along_the_drives_merged_classified_and_with_their_evidence(tmp_path):
    osm, ids = _network(tmp_path)
    marks = propose_marks(osm, TRACKS).set_index("mark_id")
    assert sorted(marks.index) == sorted(f"osm{ids[k]}" for k in
                                         ("four_way", "tee", "dual_w", "roundabout",
                                          "bridge_tee"))
    four = marks.loc[f"osm{ids['four_way']}"]
    assert (four.arms, four.geometry_class, four.osm_control, four.n_passes) == (
        4, "4-way", "traffic_light", 2)
    assert four.osm_node_ids == f"{ids['four_way']};{ids['slip_w']};{ids['slip_s']}"
    assert four.control_tags == "traffic_signals"
    assert four.road_classes == "primary;primary_link;residential"
    assert four.label == "Main St & Oak Ave"
    tee = marks.loc[f"osm{ids['tee']}"]
    assert (tee.arms, tee.geometry_class, tee.osm_control, tee.n_passes) == (3, "T", "none", 1)
    dual = marks.loc[f"osm{ids['dual_w']}"]  # two carriageways 12 m apart: one junction
    assert dual.osm_node_ids == f"{ids['dual_w']};{ids['dual_e']}"
    assert (dual.arms, dual.geometry_class) == (4, "4-way")
    ring = marks.loc[f"osm{ids['roundabout']}"]
    assert (ring.arms, ring.geometry_class, len(ring.osm_node_ids.split(";"))) == (
        3, "roundabout", 3)
    metric = marks.to_crs(marks.estimate_utm_crs())
    gaps = [a.distance(b) for i, a in enumerate(metric.geometry) for b in metric.geometry[i + 1:]]
    assert min(gaps) > 15.0  # no two proposals of one place
    assert abs(four.geometry.y - LAT0) < 1e-6 and abs(four.geometry.x - LON0) < 1e-6


def test_without_tracks_every_junction_of_the_extract_and_the_ramp_is_none(tmp_path):
    osm, ids = _network(tmp_path)
    marks = propose_marks(osm)
    assert f"osm{ids['far']}" in set(marks.mark_id) and len(marks) == 6  # with the bridge T


@pytest.mark.parametrize("suffix", [".geojson", ".gpkg", ".csv"])
def test_the_marks_file_imports(tmp_path, suffix):
    from drivelake.ingest.marks import read_marks

    osm, ids = _network(tmp_path)
    out = write_marks(propose_marks(osm, TRACKS), tmp_path / f"marks{suffix}")
    if suffix == ".gpkg":
        assert len(gpd.read_file(out, layer="marks")) == 5  # QGIS opens it as a layer
    rows = read_marks(out)
    assert {r["mark_id"] for r in rows} >= {f"osm{ids['four_way']}"} and len(rows) == 5
    four = next(r for r in rows if r["mark_id"] == f"osm{ids['four_way']}")
    assert four["lat_deg"] == pytest.approx(LAT0, abs=1e-6)
    assert four["label"] == "Main St & Oak Ave"


def test_bad_extracts_are_named_in_one_line(tmp_path):
    empty = tmp_path / "empty.osm"
    empty.write_text("<?xml version='1.0'?><osm version='0.6'></osm>")
    junk = tmp_path / "junk.osm.pbf"
    junk.write_bytes(b"\x00\x01not a pbf" * 50)
    osm, _ = _network(tmp_path)
    far = _track("d9", [(90_000, 90_000), (90_100, 90_000)])
    for path, tracks, message in ((empty, None, "no drivable roads"),
                                  (junk, None, "not a readable OSM file"),
                                  (tmp_path / "none.osm", None, "file not found"),
                                  (osm, far, "does not cover the drives")):
        with pytest.raises(OsmError, match=message) as info:
            propose_marks(path, tracks)
        assert str(path) in str(info.value) and "\n" not in str(info.value)


KINGS = REALDATA / "pyosmroute-kings-county/example-data"


def test_kings_county_junctions_the_phone_trips_pass(tmp_path):
    pbf = need_real(KINGS / "osm_ns/kings_cty.pbf")
    trip = next((KINGS / "test").glob("2016-03-02 17_37_41_Car - Normal Drive_Android.csv"))
    fixes = pl.read_csv(trip, skip_rows=1)
    tracks = fixes.select(pl.lit("R").alias("participant_id"), pl.lit("t1").alias("drive_id"),
                          pl.col("Longitude").alias("lon_deg"), pl.col("Latitude").alias("lat_deg"))
    marks = propose_marks(pbf, tracks).set_index("mark_id")
    # read by hand from the extract (the ways holding each node, with osmium): Highway 1 x New
    # Minas Connector Road x Cornwallis River Crossing, and New Minas Connector Road x Prospect
    # Road, both highway=traffic_signals; Gaspereau Avenue x Greenfield Road x Harvest Highway
    for node, control in ((672939110, "traffic_light"), (672948849, "traffic_light"),
                          (3624065654, "none")):
        mark = marks.loc[f"osm{node}"]
        assert (mark.arms, mark.geometry_class, mark.osm_control) == (4, "4-way", control)
    assert 25 <= len(marks) <= 60  # 33 on 2026-12-17; far fewer or more: something broke
    metric = marks.to_crs(marks.estimate_utm_crs()).geometry
    nearest = metric.apply(lambda p: metric.distance(p).nsmallest(2).iloc[-1])
    assert nearest.min() > 15.0  # no two proposals within 15 m


def test_mark_propose_along_the_lake_and_osm_control_beside_the_video_signage(tmp_path, capsys):
    from drivelake.cli import main
    from drivelake.warehouse import connect
    from tests.sql.test_evidence import _lake
    from tests.sql.test_visits import LAT0 as LAKE_LAT0
    from tests.sql.test_visits import LON0 as LAKE_LON0

    lake = _lake(tmp_path / "lake")  # a drive north from (42, -71) for 400 m
    b = OsmBuilder(LAKE_LAT0, LAKE_LON0)
    b.way([(0, -50), (0, 150), (0, 450)], highway="primary", name="North Rd")
    b.way([(-200, 150), (0, 150), (200, 150)], highway="residential", name="Cross St")
    b.node(0, 140, highway="stop")
    b.way([(-300, 1500), (0, 1500), (300, 1500)], highway="residential")  # beyond the drive
    b.way([(0, 450), (0, 1800)], highway="primary")
    osm = b.write(tmp_path / "area.osm")
    out = tmp_path / "proposed.geojson"
    assert main(["mark", "propose", "--osm", str(osm), "--lake", str(lake.root),
                 "--out", str(out)]) == 0
    assert "proposed 1 mark(s) (1 4-way)" in capsys.readouterr().out
    assert main(["mark", "import", str(out), "--lake", str(lake.root)]) == 0
    row = connect(lake).execute("SELECT mark_id, osm_control FROM visit_summary "
                                "WHERE mark_id LIKE 'osm%'").fetchall()
    assert row == [(f"osm{b.nodes[(0.0, 150.0)]}", "stop_sign")]
    assert main(["mark", "propose", "--osm", str(tmp_path / "none.osm"), "--lake",
                 str(lake.root)]) == 1
    assert "none.osm: file not found" in capsys.readouterr().err
