"""A small processed lake with proposed marks and its OSM map, shared by the review tests."""

from __future__ import annotations

import shutil
import socket
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

from drivelake.warehouse import Lake
from tests.conftest import simulated_visit


@dataclass(frozen=True)
class Study:
    src: Path  # the simulator's folder: map.osm, marks.csv, truth/
    lake: Lake
    proposed: Path  # `mark propose`'s GeoJSON


@pytest.fixture(scope="package")
def study(tmp_path_factory) -> Study:
    """One simulated 14 s drive (640x360) ingested with its marks, stop lines and motion run,
    and marks proposed from the simulator's OSM map along it (one junction), plus one
    hand-made proposal mid-block."""
    import geopandas as gpd
    import pandas as pd

    from drivelake.maps.propose import drive_tracks, propose_marks, write_marks

    src, lake = simulated_visit(tmp_path_factory, "review")
    tracks = drive_tracks(lake)
    marks = propose_marks(src / "map.osm", tracks)
    # and one a person would reject or move: a point on the track that is no junction
    fix = tracks.row(tracks.height // 4, named=True)
    extra = gpd.GeoDataFrame({"mark_id": ["hand1"], "label": ["mid-block"], "arms": [2]},
                             geometry=gpd.points_from_xy([fix["lon_deg"]], [fix["lat_deg"]]),
                             crs=marks.crs)
    proposed = write_marks(pd.concat([marks, extra], ignore_index=True),
                           src / "proposed.geojson")
    return Study(src, lake, proposed)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def served(app):
    """The app on a free 127.0.0.1 port in a thread; yields its base URL."""
    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("the review app did not start")
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def copy_lake(lake: Lake, to: Path) -> Lake:
    shutil.copytree(lake.root, to)
    return Lake(to)
