"""Declared, versioned Arrow schemas of every lake table.

Keys come first and are named the same in every table (`participant_id, drive_id`, then the
table's own key); values carry their unit in the name. A schema change bumps `version`; new
columns are nullable so old files still read (`union_by_name`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import pyarrow as pa

UTC_TS: Final = pa.timestamp("us", tz="UTC")
LOCAL_TS: Final = pa.timestamp("us")


@dataclass(frozen=True)
class TableSpec:
    """One lake table: its schema, its sort key and how it is laid out on disk."""

    name: str
    version: int
    schema: pa.Schema
    sort_keys: tuple[str, ...]
    per_drive: bool = True  # hive-partitioned, one file per drive; else one file per batch

    @property
    def columns(self) -> list[str]:
        return self.schema.names


def _fields(*pairs: tuple[str, pa.DataType], required: tuple[str, ...] = ()) -> pa.Schema:
    return pa.schema([pa.field(n, t, nullable=n not in required) for n, t in pairs])


DRIVE_KEYS: Final = ("participant_id", "drive_id")

DRIVES = TableSpec(
    name="drives",
    version=2,
    sort_keys=DRIVE_KEYS,
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("drive_date", pa.date32()),
        ("start_utc", UTC_TS),
        ("end_utc", UTC_TS),
        ("duration_s", pa.float64()),
        ("time_zone", pa.string()),
        ("source_dir", pa.string()),
        ("source_hash", pa.string()),  # ingest version + fingerprints of every input file
        ("profile_file", pa.string()),
        ("profile_fingerprint", pa.string()),
        ("log_file", pa.string()),
        ("log_fingerprint", pa.string()),
        ("scene_files", pa.list_(pa.string())),
        ("scene_fingerprints", pa.list_(pa.string())),
        ("scene_codec", pa.string()),
        ("scene_fps", pa.float64()),
        ("scene_width_px", pa.int32()),
        ("scene_height_px", pa.int32()),
        ("scene_frames", pa.int64()),
        ("cabin_files", pa.list_(pa.string())),
        ("cabin_fingerprints", pa.list_(pa.string())),
        ("cabin_codec", pa.string()),
        ("cabin_fps", pa.float64()),
        ("cabin_width_px", pa.int32()),
        ("cabin_height_px", pa.int32()),
        ("cabin_frames", pa.int64()),
        ("clock_source", pa.string()),  # overlay | log | creation_time | file_name | start_utc
        ("clock_evidence", pa.string()),
        ("clock_confidence", pa.float64()),  # overlay: share of frames read; log: peak r
        ("n_waypoints", pa.int64()),
        ("dist_m", pa.float64()),
        ("problems", pa.list_(pa.string())),
        required=DRIVE_KEYS + ("drive_date",),
    ),
)

WAYPOINTS = TableSpec(
    name="waypoints",
    version=3,  # 3: log_course_deg
    sort_keys=DRIVE_KEYS + ("seq",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("seq", pa.int32()),  # line order in the drive log
        ("ts_utc", UTC_TS),
        ("lat_deg", pa.float64()),
        ("lon_deg", pa.float64()),
        ("log_speed_mps", pa.float32()),
        ("log_course_deg", pa.float32()),  # course over ground as logged (NULL: none logged)
        # ok | duplicate | out_of_order | jump | private (in a home zone: position masked)
        ("flag", pa.string()),
        ("usable", pa.bool_()),
        ("source", pa.string()),  # log (the drive log) | overlay (positions the video shows)
        required=DRIVE_KEYS + ("seq",),
    ),
)

FRAMES = TableSpec(
    name="frames",
    version=2,  # 2: time_conf, speed_conf
    sort_keys=DRIVE_KEYS + ("camera", "frame"),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("camera", pa.string()),  # scene | cabin
        ("frame", pa.int64()),  # 0-based over the drive's ordered segments
        ("segment", pa.int16()),
        ("pts_s", pa.float64()),  # container time, continuous across segments
        ("overlay_time", LOCAL_TS),  # what the overlay shows, local wall time
        ("time_flag", pa.string()),  # ok | unreadable | low_confidence | rejected | no_overlay
        ("ts_utc", UTC_TS),  # fitted drive clock, frame-accurate
        ("overlay_speed", pa.float32()),  # as shown, in the profile's unit
        ("speed_mps", pa.float32()),  # accepted speed; null when unreadable, '---' or rejected
        ("speed_flag", pa.string()),  # ok | dashes | unreadable | low_confidence | out_of_range
        #                               | accel | no_overlay
        ("dist_m", pa.float64()),  # integral of speed over ts_utc from the drive start
        ("time_conf", pa.float32()),  # OCR confidence (0-1) of the clock reading; null: none
        ("speed_conf", pa.float32()),  # OCR confidence (0-1) of the speed reading; null: none
        required=DRIVE_KEYS + ("camera", "frame"),
    ),
)

MARKS = TableSpec(
    name="marks",
    version=2,
    sort_keys=("mark_id",),
    per_drive=False,
    schema=_fields(
        ("mark_id", pa.string()),
        ("lat_deg", pa.float64()),
        ("lon_deg", pa.float64()),
        ("label", pa.string()),
        ("source_file", pa.string()),
        # the map's signage (`mark propose`: traffic_light | stop_sign | give_way | none),
        # evidence beside the video's; NULL where the marks file does not say
        ("osm_control", pa.string()),
        required=("mark_id", "lat_deg", "lon_deg"),
    ),
)

# Who the participants are (ingest/participants.py, from SRC/participants.csv|toml): the group a
# study compares (e.g. vfl, control), the side of any visual-field loss, and the file's other
# columns as one JSON object (`attributes_json ->> 'age'`).
PARTICIPANTS = TableSpec(
    name="participants",
    version=1,
    sort_keys=("participant_id",),
    per_drive=False,
    schema=_fields(
        ("participant_id", pa.string()),
        ("group_label", pa.string()),  # NULL: not in any group
        ("field_loss_side", pa.string()),  # left | right | both | none; NULL: not stated
        ("attributes_json", pa.string()),
        ("source_file", pa.string()),
        required=("participant_id",),
    ),
)

# Home zones (ingest/privacy.py): the places whose positions the lake must not keep, as the
# closed outer ring of each polygon (a circle as a 64-gon). A NULL participant_id: a zone of
# every participant (the lake's config); else one participant's (their profile).
PRIVACY_ZONES = TableSpec(
    name="privacy_zones",
    version=1,
    sort_keys=("zone_id", "vertex_no"),
    per_drive=False,
    schema=_fields(
        ("participant_id", pa.string()),
        ("zone_id", pa.string()),
        ("vertex_no", pa.int32()),
        ("lat_deg", pa.float64()),
        ("lon_deg", pa.float64()),
        ("source_file", pa.string()),
        required=("zone_id", "vertex_no", "lat_deg", "lon_deg"),
    ),
)

RUNS = TableSpec(
    name="runs",
    version=1,
    sort_keys=("run_id", "participant_id", "drive_id", "step"),
    per_drive=False,
    schema=_fields(
        ("run_id", pa.string()),
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("step", pa.string()),  # ingest, or a processor name
        ("code_version", pa.string()),
        ("params_hash", pa.string()),
        ("source", pa.string()),
        ("started_utc", UTC_TS),
        ("duration_s", pa.float64()),
        ("status", pa.string()),  # ok | failed | skipped
        ("message", pa.string()),
        required=("run_id", "step", "status"),
    ),
)

# Derived tables: every row traces to the processor (name:version) and its parameter hash.
PROVENANCE: Final = (("processor", pa.string()), ("params_hash", pa.string()))

STOPLINE_PEAKS = TableSpec(
    name="stopline_peaks",
    version=1,
    sort_keys=DRIVE_KEYS + ("frame", "row_px"),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("frame", pa.int64()),  # scene frame
        ("row_px", pa.float32()),  # peak row inside the ROI, 0 = ROI top, in frame pixels
        ("roi_height_px", pa.float32()),
        ("angle_deg", pa.float32()),  # ROI rotation that gave the sharpest profile
        ("height", pa.float32()),  # normalised profile value at the peak (0..1)
        ("prominence", pa.float32()),
        ("width_px", pa.float32()),
        *PROVENANCE,
        required=DRIVE_KEYS + ("frame",),
    ),
)

STOPLINE_CROSSINGS = TableSpec(
    name="stopline_crossings",
    version=1,
    sort_keys=DRIVE_KEYS + ("crossing_no",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("crossing_no", pa.int32()),
        ("first_frame", pa.int64()),  # the line first seen (top half of the ROI)
        ("last_frame", pa.int64()),  # the line last seen (bottom half)
        ("crossing_frame", pa.int64()),  # last frame + the crossing buffer (1 m) travelled
        ("crossing_ts_utc", UTC_TS),
        ("crossing_dist_m", pa.float64()),
        ("n_frames", pa.int32()),
        ("travel_m", pa.float64()),  # distance travelled while the line was tracked
        *PROVENANCE,
        required=DRIVE_KEYS + ("crossing_no",),
    ),
)

MOTION = TableSpec(
    name="motion",
    version=1,
    sort_keys=DRIVE_KEYS + ("frame",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("frame", pa.int64()),
        ("m1_px", pa.float32()),  # median horizontal flow of the 2 central block columns
        ("m2_px", pa.float32()),  # median of |col i| + |col 13-i| over the 5 outer pairs
        ("m1_smooth_px", pa.float32()),  # moving median (15 frames)
        ("m2_smooth_px", pa.float32()),
        ("yaw_rate_dps", pa.float32()),  # m1_smooth as camera yaw rate, + = left
        *PROVENANCE,
        required=DRIVE_KEYS + ("frame",),
    ),
)

TURNS = TableSpec(
    name="turns",
    version=2,
    sort_keys=DRIVE_KEYS + ("turn_no",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("turn_no", pa.int32()),
        ("direction", pa.string()),  # left | right
        ("start_frame", pa.int64()),
        ("peak_frame", pa.int64()),
        ("end_frame", pa.int64()),
        ("start_ts_utc", UTC_TS),
        ("peak_ts_utc", UTC_TS),
        ("end_ts_utc", UTC_TS),
        ("peak_height", pa.float32()),  # normalised |M1| at the peak
        ("span_m", pa.float64()),  # distance travelled from start to end
        ("peak_speed_mps", pa.float32()),
        ("heading_change_deg", pa.float32()),  # |integrated yaw rate| from start to end
        *PROVENANCE,
        required=DRIVE_KEYS + ("turn_no",),
    ),
)

OBJECTS = TableSpec(
    name="objects",
    version=3,
    sort_keys=DRIVE_KEYS + ("frame", "det_no"),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("frame", pa.int64()),  # scene frame (every Nth when so configured)
        ("det_no", pa.int16()),
        # person bicycle car motorcycle bus truck 'traffic light' 'stop sign'
        ("class", pa.string()),
        ("score", pa.float32()),
        ("x0_px", pa.float32()),
        ("y0_px", pa.float32()),
        ("x1_px", pa.float32()),
        ("y1_px", pa.float32()),
        # traffic lights: red | amber | green | unknown (lamp not readable); NULL otherwise
        ("light_state", pa.string()),
        ("track_no", pa.int32()),  # its object_tracks row; NULL: a stop sign, or too short to track
        ("detector", pa.string()),
        ("every_n_frames", pa.int16()),  # the detector ran on every Nth frame (1 = all)
        *PROVENANCE,
        required=DRIVE_KEYS + ("frame", "det_no"),
    ),
)

HEADPOSE = TableSpec(  # written by the cabin processor (issue 5); declared so views bind
    name="headpose",
    version=3,
    sort_keys=DRIVE_KEYS + ("frame",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("frame", pa.int64()),  # cabin frame
        ("yaw_deg", pa.float32()),  # relative to the driver's straight ahead, + = left
        ("pitch_deg", pa.float32()),  # + = up
        ("roll_deg", pa.float32()),
        ("yaw_raw_deg", pa.float32()),  # as the model sees it, before the forward offset
        ("yaw_offset_deg", pa.float32()),  # the drive's forward offset: yaw_raw - yaw
        ("score", pa.float32()),
        ("x0_px", pa.float32()),
        ("y0_px", pa.float32()),
        ("x1_px", pa.float32()),
        ("y1_px", pa.float32()),
        ("face_found", pa.bool_()),  # False: the box is carried from an earlier frame or the crop
        # face: detected on this frame | tracked: the box carried from the last detection |
        # crop: no face seen yet, the whole crop | interpolated: between estimated frames
        ("pose_source", pa.string()),
        *PROVENANCE,
        required=DRIVE_KEYS + ("frame",),
    ),
)

OBJECT_TRACKS = TableSpec(
    name="object_tracks",
    version=1,
    sort_keys=DRIVE_KEYS + ("track_no",),
    schema=_fields(
        ("participant_id", pa.string()),
        ("drive_id", pa.string()),
        ("track_no", pa.int32()),
        ("kind", pa.string()),  # vehicle | person | cyclist | signal (a traffic-light head)
        ("class", pa.string()),  # the group's class with the largest summed score
        ("first_frame", pa.int64()),  # scene frames of its first and last detection
        ("last_frame", pa.int64()),
        ("n_detections", pa.int32()),
        ("max_height_px", pa.float32()),
        ("side", pa.string()),  # left | ahead | right of the frame's middle fifth (median)
        ("first_side", pa.string()),  # the same at its first and last detection
        ("last_side", pa.string()),
        *PROVENANCE,
        required=DRIVE_KEYS + ("track_no",),
    ),
)

TABLES: Final[dict[str, TableSpec]] = {t.name: t for t in (
    DRIVES, WAYPOINTS, FRAMES, MARKS, PARTICIPANTS, PRIVACY_ZONES, RUNS, STOPLINE_PEAKS,
    STOPLINE_CROSSINGS,
    MOTION, TURNS, OBJECTS, OBJECT_TRACKS, HEADPOSE)}


def spec(name: str) -> TableSpec:
    """The declared spec of table `name`; KeyError names the known tables."""
    try:
        return TABLES[name]
    except KeyError:
        raise KeyError(f"unknown table {name!r}; known: {', '.join(TABLES)}") from None
