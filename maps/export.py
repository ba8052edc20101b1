"""`drivelake export geo`: the lake's places as a GeoPackage or a folder of GeoParquet files, and
one map PNG per participant of their drives and the marks they visited.

The layers are `warehouse.geo`'s (tracks, fixes, marks, visits, bounds), read through the views,
so home zones stay masked. The maps use plain axes in metres of the participant's UTM zone (no
tiles: nothing is fetched); a home zone shows as a gap in the track.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import geopandas as gpd
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from drivelake.maps.crs import local_crs  # noqa: E402
from drivelake.warehouse import geo  # noqa: E402
from drivelake.warehouse.lake import Lake  # noqa: E402


def _write_gpkg(layers: dict[str, gpd.GeoDataFrame], out: Path) -> None:
    tmp = out.with_name(f".{out.stem}.tmp.gpkg")
    tmp.unlink(missing_ok=True)
    for name, frame in layers.items():
        kind = "MultiLineString" if name == "tracks" else "Point"
        frame.to_file(tmp, layer=name, driver="GPKG", geometry_type=kind)
    os.replace(tmp, out)


def _write_folder(layers: dict[str, gpd.GeoDataFrame], out: Path) -> None:
    tmp = out.with_name(f".{out.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, frame in layers.items():
        frame.to_parquet(tmp / f"{name}.parquet")
    if out.exists():
        shutil.rmtree(out)
    os.replace(tmp, out)


def participant_maps(layers: dict[str, gpd.GeoDataFrame], folder: Path) -> list[Path]:
    """<folder>/<participant>.png: their tracks and the marks they visited (sized by visits)."""
    folder.mkdir(parents=True, exist_ok=True)
    tracks, visits, marks = layers["tracks"], layers["visits"], layers["marks"]
    written = []
    for pid, own in tracks.groupby("participant_id"):
        bounds = own.total_bounds
        crs = local_crs([(bounds[0] + bounds[2]) / 2], [(bounds[1] + bounds[3]) / 2])
        fig, ax = plt.subplots(figsize=(8, 8))
        own.to_crs(crs).plot(ax=ax, column="drive_id", linewidth=1.2, cmap="tab20")
        counts = visits[visits["participant_id"] == pid].groupby("mark_id").size()
        seen = marks[marks["mark_id"].isin(counts.index)].to_crs(crs)
        if len(seen):
            sizes = 20 + 15 * counts.reindex(seen["mark_id"]).to_numpy()
            ax.scatter(seen.geometry.x, seen.geometry.y, s=sizes, c="crimson", zorder=3,
                       label="visited marks (size: visits)")
            ax.legend(loc="best")
        ax.set_aspect("equal")
        ax.ticklabel_format(useOffset=False, style="plain")
        ax.set_xlabel(f"easting (m, {crs.name})")
        ax.set_ylabel("northing (m)")
        ax.set_title(f"{pid}: {len(own)} drive(s), {int(counts.sum())} visit(s) "
                     f"at {len(counts)} mark(s)")
        fig.tight_layout()
        path = folder / f"{pid}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def export_geo(lake: Lake, out: str | os.PathLike) -> tuple[Path, dict[str, int], list[Path]]:
    """Write every layer to `out` (.gpkg: one GeoPackage; else a folder of GeoParquet files)
    and the participants' maps (in `<out>/maps`, or `<stem>_maps` beside a GeoPackage);
    returns the path, the rows per layer and the maps."""
    out = Path(out)
    layers = geo.layers(lake)
    if out.suffix.lower() == ".gpkg":
        _write_gpkg(layers, out)
        maps = participant_maps(layers, out.with_name(f"{out.stem}_maps"))
    else:
        _write_folder(layers, out)
        maps = participant_maps(layers, out / "maps")
    return out, {name: len(frame) for name, frame in layers.items()}, maps
