"""Named parameters of the SQL rules, with the paper's defaults, overridable per study region.

The SQL views read them through `param('name')`; the `params` view shows what is in force and
where each value came from. Overrides come from a TOML file (`--params FILE`,
`$DRIVELAKE_PARAMS`, or `<lake>/params.toml`), flat or under `[params]`; no SQL is edited.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Final

PARAMS_ENV: Final = "DRIVELAKE_PARAMS"
LAKE_PARAMS_FILE: Final = "params.toml"


@dataclass(frozen=True)
class Param:
    name: str
    value: float
    unit: str
    description: str
    source: str = "paper"  # where the default comes from


DEFAULTS: Final[tuple[Param, ...]] = (
    # visits (4.1, DESIGN): one pass of one drive past one mark
    Param("visit_half_window_m", 100.0, "m", "travelled distance either side of closest approach"),
    Param("visit_search_radius_m", 200.0, "m", "waypoints this near a mark can belong to a pass",
          "drivelake"),
    Param("visit_max_approach_m", 50.0, "m", "closest approach beyond this: not a plausible pass",
          "drivelake"),
    Param("visit_outlier_m", 12.0, "m", "a fix this far off the line through its neighbours is "
          "a GPS outlier", "drivelake"),
    Param("visit_max_gps_gap_s", 10.0, "s", "waypoints this far apart around the closest approach: "
          "GPS gap", "drivelake"),
    # frame counts (the `frames` parameters below) are at this rate, the paper's cameras'; a
    # drive recorded at another rate has them scaled by its own (20 frames = 10 at 15 fps)
    Param("reference_fps", 30.0, "frames/s", "frame rate the frame counts below refer to"),
    # signage (4.4)
    Param("signage_min_frames", 20.0, "frames", "stop sign / traffic light present in more frames"),
    Param("signage_before_m", 70.0, "m", "signs and lights count from this far before the closest "
          "approach ...", "drivelake"),
    # past the junction the view is of the road beyond: after a turn the next junction's signal
    # came within range 30-40 m on (held-out seed 11212 read an uncontrolled junction as lit)
    Param("signage_after_m", 20.0, "m", "... to this far after it", "drivelake"),
    Param("reference_height_px", 1080.0, "px", "frame height the pixel limits below refer to"),
    Param("stop_sign_max_height_px", 150.0, "px", "taller stop-sign boxes are false positives"),
    Param("stop_sign_min_x_share", 0.5, "share",
          "stop signs count only right of this share of width"),
    Param("stop_sign_track_gap_frames", 10.0, "frames", "a stop sign is followed past the height "
          "limit to where it leaves the view, through gaps of at most this", "drivelake"),
    Param("traffic_light_max_height_px", 85.0, "px",
          "taller traffic-light boxes are false positives"),
    Param("traffic_light_central_share", 0.7, "share", "traffic lights count only in this central "
          "share of the width"),
    Param("traffic_light_track_gap_frames", 10.0, "frames", "a qualifying traffic light is "
          "followed through taller boxes across gaps of at most this", "drivelake"),
    Param("traffic_window_s", 1.0, "s", "traffic density is a moving average over this window"),
    Param("cross_traffic_min_aspect", 1.6, "ratio", "a vehicle box this many times wider than "
          "tall is seen side-on: cross traffic", "drivelake"),
    Param("crossing_max_turn_deg", 20.0, "deg", "a tracked vehicle that went from one side of "
          "the view to the other crossed the ego's path only if the ego turned less than this "
          "meanwhile", "drivelake"),
    Param("light_state_window_s", 3.0, "s", "the light at the approach is the state read most "
          "often in this long before entry", "drivelake"),
    Param("pedestrian_entry_window_s", 2.0, "s", "people tracked ahead within this of entry are "
          "on the crossing at entry", "drivelake"),
    # bounds (4.5)
    Param("light_single_entry_before_m", 15.0, "m", "entry this far before passing a single array"),
    Param("light_single_exit_after_m", 15.0, "m", "exit this far after passing a single array"),
    Param("light_multi_exit_after_m", 2.5, "m",
          "exit this far after passing the last of several arrays"),
    Param("light_density_smooth_frames", 5.0, "frames", "the traffic-light density curve is a "
          "centred mean over this many frames either side", "drivelake"),
    Param("light_peak_separation_frames", 20.0, "frames", "density peaks (arrays) are at least "
          "this far apart", "drivelake"),
    Param("light_peak_min_share", 0.25, "share", "a density peak is at least this share of the "
          "visit's highest", "drivelake"),
    Param("light_array_separation_m", 5.0, "m", "density peaks closer than this in travel are "
          "one array", "drivelake"),
    Param("light_valley_max_share", 0.5, "share", "two arrays need the density between them to "
          "fall to this share of the lower peak", "drivelake"),
    Param("stop_sign_exit_after_entry_m", 30.0, "m",
          "exit this far after entry at a stop sign, no turn"),
    Param("halt_max_speed_mps", 0.3, "m/s", "at or below this speed the vehicle is halted",
          "drivelake"),
    Param("halt_min_s", 1.0, "s", "shorter stand-stills are not halts", "drivelake"),
    Param("halt_max_m2_px", 1.0, "px", "where motion ran, M2 (at reference_height_px) at or "
          "below this confirms a halt", "drivelake"),
    Param("halt_speed_slack_mps", 2.0, "m/s", "where M2 says still, the lagging overlay speed may "
          "still show this much", "drivelake"),
    Param("halt_near_line_m", 10.0, "m", "a halt this close before the stop line counts for entry",
          "drivelake"),
    Param("association_max_m", 50.0, "m", "turns and stop lines further from the closest approach "
          "belong to another intersection", "drivelake"),
    # scans (4.6)
    Param("scan_yaw_threshold_deg", 20.0, "deg", "a scan is |yaw| beyond this"),
    Param("scan_min_frames", 5.0, "frames", "... for at least this many frames"),
    Param("scan_min_return_frames", 5.0, "frames", "a return inside the threshold this short, "
          "between stretches beyond it on one side, does not end the scan", "drivelake"),
    Param("approach_zone_m", 20.0, "m", "scans this far before entry are in the approach zone"),
    Param("entry_window_s", 5.0, "s", "scans within this of entry"),
    Param("scan_min_pose_coverage", 0.5, "share", "a zone's scan metrics are NULL (not measured) "
          "where fewer of its cabin frames have a head pose", "drivelake"),
)


class ParamsError(ValueError):
    """A parameter file that cannot be used; the message names the file and the key."""


def params_file(lake_root: Path, explicit: str | os.PathLike | None = None) -> Path | None:
    """The override file in force: explicit, else $DRIVELAKE_PARAMS, else <lake>/params.toml."""
    chosen = explicit or os.environ.get(PARAMS_ENV)
    if chosen:
        return Path(chosen)
    candidate = lake_root / LAKE_PARAMS_FILE
    return candidate if candidate.exists() else None


def load_params(path: Path | None) -> list[Param]:
    """Defaults with the overrides in `path` applied."""
    if path is None:
        return list(DEFAULTS)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ParamsError(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamsError(f"{path}: not valid TOML ({exc})") from None
    overrides = data.get("params", {k: v for k, v in data.items() if k != "privacy"})
    known = {p.name: p for p in DEFAULTS}
    for key, value in overrides.items():
        if key not in known:
            raise ParamsError(f"{path}: [{key}] unknown parameter; known: {', '.join(known)}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamsError(f"{path}: [{key}] must be a number, got {value!r}")
        if key.startswith("reference_") and not value > 0:
            raise ParamsError(f"{path}: [{key}] must be above 0 (the rules divide by it), "
                              f"got {value!r}")
    return [Param(p.name, float(overrides[p.name]), p.unit, p.description, str(path))
            if p.name in overrides else p for p in DEFAULTS]
