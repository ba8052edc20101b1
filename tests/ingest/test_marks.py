"""Intersection marks from CSV and GeoJSON into the marks table."""

import json

import pytest

from drivelake.ingest.marks import MarksError, import_marks
from drivelake.warehouse import Lake, connect


def test_csv_and_geojson_marks_land_in_one_table(tmp_path):
    lake = Lake(tmp_path / "lake")
    csv_file = tmp_path / "a.csv"
    csv_file.write_text("mark_id,lat,lon,label\nA1,42.1,-71.1,Main & 1st\nA2,42.2,-71.2,\n")
    geo = tmp_path / "b.geojson"
    geo.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"id": "B1", "label": "roundabout"},
         "geometry": {"type": "Point", "coordinates": [-71.3, 42.3]}}]}))
    assert import_marks(csv_file, lake) == 2 and import_marks(geo, lake) == 1
    rows = connect(lake).execute(
        "SELECT mark_id, lat_deg, lon_deg, label FROM marks ORDER BY 1").fetchall()
    assert rows == [("A1", 42.1, -71.1, "Main & 1st"), ("A2", 42.2, -71.2, None),
                    ("B1", 42.3, -71.3, "roundabout")]
    import_marks(csv_file, lake)  # re-import replaces, no duplicates
    assert connect(lake).execute("SELECT count(*) FROM marks").fetchone() == (3,)


@pytest.mark.parametrize("name, body, message", [
    ("m.csv", "id,lat,lon\nA,42,-71\nB,north,-71\n", "line 3: lat/lon 'north'"),
    ("m.csv", "name,x,y\nA,1,2\n", "header needs mark_id"),
    ("m.csv", "id,lat,lon\nA,42,-71\nA,43,-71\n", "appears twice"),
    ("m.csv", "id,lat,lon\nA,95,-71\n", "out of range"),
    ("m.geojson", "{not json", "not valid JSON"),
    ("m.geojson", json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "LineString", "coordinates": []}}]}), "not Point"),
])
def test_broken_marks_files_name_the_file_and_place(tmp_path, name, body, message):
    path = tmp_path / name
    path.write_text(body)
    with pytest.raises(MarksError, match=message) as err:
        import_marks(path, Lake(tmp_path / "lake"))
    assert str(err.value).startswith(str(path))


def test_mark_id_taken_by_another_file_is_refused(tmp_path):
    lake = Lake(tmp_path / "lake")
    (tmp_path / "a.csv").write_text("id,lat,lon\nX,42,-71\n")
    (tmp_path / "b.csv").write_text("id,lat,lon\nX,43,-71\n")
    import_marks(tmp_path / "a.csv", lake)
    with pytest.raises(MarksError, match="already imported"):
        import_marks(tmp_path / "b.csv", lake)
