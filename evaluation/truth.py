"""Ground-truth visits, as a lab annotates them (or the simulator writes them).

One row per annotated pass of a drive past a marked intersection, in CSV or Parquet:

| column | required | meaning |
|---|---|---|
| `drive_id` | yes | the lake's drive id |
| `mark_id` | yes | the mark the visit belongs to |
| `signage` | yes | `stop_sign`, `traffic_light` or `none` |
| `maneuver` | yes | `left`, `right` or `straight` |
| `entry_frame`, `exit_frame` | yes | scene-video frame numbers of entry and exit |
| `entry_ts_utc`, `exit_ts_utc` | no | else taken from the lake's frame clock |
| `entry_dist_m` | no | your odometer at entry (m from the drive's start), compared apart |
| `lighting` | no | `day`, `dusk` or `night`: Table 1 gains a row for each |
| `physical_entry_frame`, `physical_exit_frame` | no | bounds by the road's geometry (1) |
| `visit_id` | no | the lake's visit the annotator saw (2) |

(1) A second set of bounds from the road itself: entry when the front bumper is over the stop
line or the crossing road's near edge, exit when the rear bumper is past the junction box;
reported apart as `physical`.

(2) As `drivelake review` writes it for a sample of visits: only the named visits are then
estimates to match, so the visits nobody annotated do not count as extra.

`entry_frame`/`exit_frame` are the bounds by the paper's section 4.5 criteria, as its annotators
marked them.

`--truth` names that file, or a folder holding `visits.parquet` or `visits.csv`.

Optionally, beside it, `turns.parquet` or `turns.csv`: every arc the drives enter, one row each,
with `drive_id`, `kind` (`turn` at an intersection, `bend` for a road curve that is not a
turn), `direction` (`left`/`right`), `start_frame`, `end_frame`. With it the report gains a
`turns` section (direction accuracy, start/end error, false turns on bends and straights).

Optionally also `stoplines.parquet` or `stoplines.csv`: each painted stop line a drive crosses,
with `drive_id`, `crossing_frame` and optionally `contrast` (0..1 of fresh paint; lines under
0.5 count as faint). The report then gains a `stoplines` section (visible lines crossed within
+-3 frames, faint lines found, false crossings).

Optionally also `signage_boxes.parquet` or `.csv`: every frame's stop-sign and traffic-light
boxes (`drive_id`, `frame`, `class`, `x0_px`, `y0_px`, `x1_px`, `y1_px`); the report then gains
`objects`, the detector's recall per class and box height on the frames it looked at.

Optionally also `headpose.parquet` or `.csv`: the true head yaw per cabin frame (`drive_id`,
`frame`, `yaw_deg`, + = the driver's left); the report gains `headpose`, the yaw error per 15 deg
bin and the share of frames with a pose. And `scans.parquet` or `.csv`: the true head scans
(`drive_id`, `direction`, `start_frame`, `peak_frame`, `end_frame` in cabin frames,
`peak_yaw_deg`); the report gains `scans`, recall, precision and peak error per zone.

Optionally also `road_users.parquet` or `.csv` (every frame's cars and pedestrians with a
`user_id`; `visible_share` where known): the report gains `vehicle_counts`, tracked unique
vehicles per visit against the truth's. Where a `drives.parquet` or `.csv` beside it says each
drive's `lighting` (and optionally `glare`, the sun's veil, 0 for none), those counts are also
given by the drive's light.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from drivelake.evaluation.headpose import HEADPOSE_COLUMNS
from drivelake.evaluation.objects import BOX_COLUMNS
from drivelake.evaluation.scans import SCAN_COLUMNS
from drivelake.evaluation.stoplines import STOPLINE_COLUMNS
from drivelake.evaluation.turns import TURN_COLUMNS

REQUIRED: Final = ("drive_id", "mark_id", "signage", "maneuver", "entry_frame", "exit_frame")
SIGNAGE: Final = ("stop_sign", "traffic_light", "none")
MANEUVERS: Final = ("left", "right", "straight")
FOLDER_FILES: Final = ("visits.parquet", "visits.csv")


class TruthError(ValueError):
    """A truth file that cannot be used; the message names the file and the problem."""


def truth_file(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        for name in FOLDER_FILES:
            if (path / name).is_file():
                return path / name
        raise TruthError(f"{path}: no {' or '.join(FOLDER_FILES)} in this folder")
    if not path.is_file():
        raise TruthError(f"{path}: no such truth file")
    return path


def _read(path: Path, required: tuple[str, ...]) -> pa.Table:
    """A CSV or Parquet truth table with its required columns; TruthError naming the file."""
    try:
        table = pq.read_table(path) if path.suffix == ".parquet" else pacsv.read_csv(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise TruthError(f"{path}: unreadable ({str(exc).splitlines()[0]})") from None
    missing = [c for c in required if c not in table.column_names]
    if missing:
        raise TruthError(f"{path}: missing column(s) {', '.join(missing)}")
    return table


def load_truth(path: str | Path) -> pa.Table:
    """The truth visits, checked: required columns, known categories, integer frames."""
    path = truth_file(path)
    table = _read(path, REQUIRED)
    for column, allowed in (("signage", SIGNAGE), ("maneuver", MANEUVERS)):
        bad = sorted({v for v in table[column].to_pylist() if v not in allowed}, key=str)
        if bad:
            raise TruthError(f"{path}: {column} {bad} not one of {', '.join(allowed)}")
    for column in ("entry_frame", "exit_frame", "physical_entry_frame", "physical_exit_frame"):
        if column in table.column_names and not pa.types.is_integer(table[column].type):
            try:
                table = table.set_column(table.schema.get_field_index(column), column,
                                         table[column].cast(pa.int64()))
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                raise TruthError(f"{path}: {column} must be whole frame numbers") from None
    if table.num_rows == 0:
        raise TruthError(f"{path}: no truth rows")
    return table


def _beside(path: str | Path, stem: str) -> Path | None:
    """`<stem>.parquet` or `<stem>.csv` beside the visits file; None where neither is."""
    folder = truth_file(path).parent
    return next((folder / n for n in (f"{stem}.parquet", f"{stem}.csv") if (folder / n).is_file()),
                None)


def load_turns(path: str | Path) -> pa.Table | None:
    """The truth arcs beside the visits file, checked; None where there is none."""
    found = _beside(path, "turns")
    if found is None:
        return None
    table = _read(found, TURN_COLUMNS)
    bad = sorted({str(v) for v in table["kind"].to_pylist() if v not in ("turn", "bend")})
    if bad:
        raise TruthError(f"{found}: unknown kind value(s) {', '.join(bad)}")
    return table


def load_stoplines(path: str | Path) -> pa.Table | None:
    """The truth stop lines beside the visits file, checked; None where there are none."""
    found = _beside(path, "stoplines")
    return None if found is None else _read(found, STOPLINE_COLUMNS)


def load_signage_boxes(path: str | Path) -> pa.Table | None:
    """The truth signage boxes beside the visits file, checked; None where there are none."""
    found = _beside(path, "signage_boxes")
    return None if found is None else _read(found, BOX_COLUMNS)


ROAD_USER_COLUMNS: Final = ("drive_id", "frame", "user_id", "kind", "x0_px", "y0_px", "x1_px",
                             "y1_px")
BESIDE_COLUMNS: Final = {"headpose": HEADPOSE_COLUMNS, "scans": SCAN_COLUMNS,
                         "road_users": ROAD_USER_COLUMNS}


def load_beside(path: str | Path, stem: str) -> pa.Table | None:
    """An optional truth table beside the visits file (`headpose`, `scans`, `road_users`),
    checked for its columns; None where there is none."""
    found = _beside(path, stem)
    return None if found is None else _read(found, BESIDE_COLUMNS[stem])


def load_drive_light(path: str | Path) -> list[dict[str, object]] | None:
    """(`drive_id`, `lighting`, `glare`) per drive from the `drives` table beside the visits
    file; None where there is none or it does not say the light (it is only a breakdown)."""
    found = _beside(path, "drives")
    if found is None:
        return None
    table = _read(found, ())
    if not {"drive_id", "lighting"} <= set(table.column_names):
        return None
    glare = table["glare"].to_pylist() if "glare" in table.column_names else [0.0] * len(table)
    return [{"drive_id": d, "lighting": light, "glare": g} for d, light, g in
            zip(table["drive_id"].to_pylist(), table["lighting"].to_pylist(), glare, strict=True)]
