"""The vehicle profile (TOML) as one frozen, typed object: the only parser of `profile.toml`.

Overlay boxes and format per camera, the stop-line ROI and head crop, the camera's geometry,
ingest limits and per-processor parameter overrides. Boxes are `[x0, y0, x1, y1]` in pixels of
the frame size the profile declares (`size_px`) and are scaled to the actual video. Unknown keys
and wrong types are refused everywhere, each with the file and the key that holds it.

Consumers take sections: ingest hashes `ingest_sections()` (overlay, clock, files), each
processor hashes what it reads of its camera's section (`Processor.profile_inputs`).
"""

from __future__ import annotations

import tomllib
import zoneinfo
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Final

from drivelake.ingest.overlay.colour import TEXT_COLOURS
from drivelake.ingest.overlay.parse import DATE_ORDERS, SPEED_UNITS_MPS
from drivelake.media.boxes import PROFILE_SIZES_PX, inside, scale_box

PROFILE_NAME: Final = "profile.toml"
CAMERAS: Final = ("scene", "cabin")
TOP_KEYS: Final = ("vehicle", "time_zone", "clock", "ingest", "processors", "privacy",
                   *CAMERAS)
CLOCK_SOURCES: Final = ("auto", "overlay", "log", "creation_time", "file_name", "start_utc")


class ProfileError(ValueError):
    """A profile that cannot be used; the message names the file and the key."""


Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class OverlaySpec:
    clock_box_px: Box | None = None  # time (and usually the date)
    date_box_px: Box | None = None  # only when the date is shown apart from the time
    speed_box_px: Box | None = None
    position_box_px: Box | None = None  # latitude and longitude, where the camera shows them
    date_order: str = "YMD"
    speed_unit: str = "km/h"
    speed_lag_s: float = 0.0  # how long the shown speed trails the true speed
    seven_segment: bool = False  # LED-style digits: read as shown and with segment gaps closed
    text_colour: str = "any"  # "yellow": read where the pixels are yellow (text over the scene)

    def boxes(self) -> dict[str, Box]:
        """The boxes the profile gives, by field (clock, date, speed, position)."""
        return {name.removesuffix("_box_px"): box for name in OVERLAY_BOXES
                if (box := getattr(self, name)) is not None}


OVERLAY_BOXES: Final = ("clock_box_px", "date_box_px", "speed_box_px", "position_box_px")


@dataclass(frozen=True)
class ClockSpec:
    """`[clock]`: where the drive clock comes from when the scene has no overlay (or always,
    with `source`); `file_time_pattern` is a strptime pattern found in the scene file name
    (local time, e.g. '%Y%m%d_%H%M%S')."""

    source: str = "auto"
    file_time_pattern: str | None = None


@dataclass(frozen=True)
class CameraGeometry:
    """`[scene.camera]`: the mount as the study team knows it (spec sheet, tape measure)."""

    height_m: float | None = None  # lens above the road
    hfov_deg: float | None = None  # horizontal field of view
    horizon_row_px: float | None = None  # where a level road's horizon sits (profile pixels)
    bumper_ahead_m: float | None = None  # lens to front bumper, along the road


@dataclass(frozen=True)
class EgoMaskSpec:
    """`[<camera>.ego_mask]`: what of the frame is the ego vehicle or burned in, so that no
    detection counts there: the hood's top row and any fixed bands (profile pixels)."""

    hood_row_px: float | None = None
    boxes_px: tuple[Box, ...] = ()


@dataclass(frozen=True)
class CameraSpec:
    size_px: tuple[int, int]
    file_glob: str
    overlay: OverlaySpec | None = None
    stopline_box_px: Box | None = None  # [<camera>.stopline] box_px: the stop-line ROI
    head_crop_box_px: Box | None = None  # [<camera>.head_crop] box_px: where the head is
    motion_rows_px: tuple[float, float] | None = None  # [<camera>.motion] rows_px: flow band
    geometry: CameraGeometry = field(default_factory=CameraGeometry)
    ego_mask: EgoMaskSpec | None = None

    def scale_box(self, box: Box, width_px: int, height_px: int) -> tuple[int, int, int, int]:
        """`box` in pixels of a `width_px` x `height_px` frame, clipped to it."""
        x0, y0, x1, y1 = scale_box(box, self.size_px, (width_px, height_px))
        return max(0, x0), max(0, y0), min(width_px, x1), min(height_px, y1)

    def box(self, name: str, camera: str, width_px: int,
            height_px: int) -> tuple[int, int, int, int]:
        """The `[<camera>.<name>] box_px` (stopline, head_crop) in a video's pixels; ValueError
        naming it where the profile has none or it falls outside the frame."""
        box = getattr(self, f"{name}_box_px")
        where = f"[{camera}.{name}] box_px"
        if box is None:
            raise ValueError(f"profile has no {where}")
        scaled = scale_box(box, self.size_px, (width_px, height_px))
        if not inside(scaled, (width_px, height_px)):
            raise ValueError(f"{where} {list(box)} lies outside the {width_px}x{height_px} frame")
        return scaled


@dataclass(frozen=True)
class Profile:
    """A parsed profile (plain dicts inside, so that jobs carrying it pickle to workers)."""

    path: str
    vehicle: str
    time_zone: str
    cameras: Mapping[str, CameraSpec]
    max_speed_mps: float = 70.0
    max_accel_mps2: float = 8.0
    processors: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    clock: ClockSpec = field(default_factory=ClockSpec)
    zones_file: str | None = None  # [privacy] zones, resolved beside the profile (docs/maps.md)

    def camera(self, name: str) -> CameraSpec:
        """The camera's section, or the defaults where the profile has none."""
        return self.cameras.get(name) or default_camera(name)

    def overrides(self, processor: str) -> dict[str, Any]:
        """The `[processors.<name>]` overrides (validated against its parameters)."""
        return dict(self.processors.get(processor, {}))

    def ingest_sections(self) -> dict[str, Any]:
        """Everything ingest reads: the clock and speed come from these alone."""
        return {"time_zone": self.time_zone, "clock": asdict(self.clock),
                "max_speed_mps": self.max_speed_mps,
                "max_accel_mps2": self.max_accel_mps2,
                "cameras": {n: {"size_px": c.size_px, "file_glob": c.file_glob,
                                "overlay": asdict(c.overlay) if c.overlay else None}
                            for n, c in sorted(self.cameras.items())}}


def default_camera(name: str) -> CameraSpec:
    return CameraSpec(PROFILE_SIZES_PX[name], f"{name}*")


def _fail(path: Path | str, key: str, problem: str) -> ProfileError:
    return ProfileError(f"{path}: [{key}] {problem}")


def _table(path: Path | str, key: str, value: Any, known: tuple[str, ...]) -> dict[str, Any]:
    """`value` as a TOML table with none but the `known` keys."""
    if not isinstance(value, dict):
        raise _fail(path, key, f"must be a table, got {value!r}")
    if unknown := sorted(set(value) - set(known)):
        raise _fail(path, f"{key}.{unknown[0]}", f"unknown key; known: {', '.join(known)}")
    return value


def _number(path: Path | str, key: str, value: Any, lo: float | None = None,
            hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(path, key, f"must be a number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise _fail(path, key, f"must be between {lo} and {hi}, got {value!r}")
    return float(value)


def _box(path: Path | str, key: str, value: Any, size: tuple[int, int]) -> Box:
    if (not isinstance(value, list) or len(value) != 4
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        raise _fail(path, key, f"must be [x0, y0, x1, y1] numbers, got {value!r}")
    x0, y0, x1, y1 = (float(v) for v in value)
    if not (0 <= x0 < x1 <= size[0] and 0 <= y0 < y1 <= size[1]):
        raise _fail(path, key, f"box {value} is empty or outside the {size[0]}x{size[1]} frame")
    return x0, y0, x1, y1


def _overlay(path: Path | str, key: str, value: Any, size: tuple[int, int]) -> OverlaySpec:
    table = _table(path, key, value, (*OVERLAY_BOXES, "date_order", "speed_unit",
                                      "speed_lag_s", "seven_segment", "text_colour"))
    date_order = str(table.get("date_order", "YMD")).upper()
    if date_order not in DATE_ORDERS:
        raise _fail(path, f"{key}.date_order", f"must be one of {DATE_ORDERS}, got {date_order!r}")
    unit = str(table.get("speed_unit", "km/h")).lower()
    if unit not in SPEED_UNITS_MPS:
        raise _fail(path, f"{key}.speed_unit",
                    f"must be one of {list(SPEED_UNITS_MPS)}, got {unit!r}")
    lag = _number(path, f"{key}.speed_lag_s", table.get("speed_lag_s", 0.0), 0, 5)
    segments = table.get("seven_segment", False)
    if not isinstance(segments, bool):
        raise _fail(path, f"{key}.seven_segment", f"must be true or false, got {segments!r}")
    colour = str(table.get("text_colour", "any")).lower()
    if colour not in TEXT_COLOURS:
        raise _fail(path, f"{key}.text_colour", f"must be one of {TEXT_COLOURS}, got {colour!r}")
    boxes = {name: _box(path, f"{key}.{name}", table[name], size)
             for name in OVERLAY_BOXES if name in table}
    if "clock_box_px" not in boxes:
        raise _fail(path, f"{key}.clock_box_px", "missing (the overlay must show the time)")
    return OverlaySpec(**boxes, date_order=date_order, speed_unit=unit, speed_lag_s=lag,
                       seven_segment=segments, text_colour=colour)


def _clock(path: Path | str, value: Any) -> ClockSpec:
    table = _table(path, "clock", value, ("source", "file_time_pattern"))
    source = table.get("source", "auto")
    if source not in CLOCK_SOURCES:
        raise _fail(path, "clock.source", f"must be one of {', '.join(CLOCK_SOURCES)}, "
                                          f"got {source!r}")
    pattern = table.get("file_time_pattern")
    if pattern is not None and (not isinstance(pattern, str) or "%" not in pattern):
        raise _fail(path, "clock.file_time_pattern",
                    f"must be a strptime pattern such as '%Y%m%d_%H%M%S', got {pattern!r}")
    if source == "file_name" and pattern is None:
        raise _fail(path, "clock.file_time_pattern", "missing (source = 'file_name' needs it)")
    return ClockSpec(source, pattern)


def _geometry(path: Path | str, key: str, value: Any) -> CameraGeometry:
    table = _table(path, key, value, ("height_m", "hfov_deg", "horizon_row_px", "bumper_ahead_m"))
    limits = {"height_m": (0.3, 5.0), "hfov_deg": (20.0, 200.0), "horizon_row_px": (None, None),
              "bumper_ahead_m": (0.0, 10.0)}
    return CameraGeometry(**{k: _number(path, f"{key}.{k}", v, *limits[k])
                             for k, v in table.items()})


def _rows(path: Path | str, key: str, value: Any, size: tuple[int, int]) -> tuple[float, float]:
    rows = _table(path, key, value, ("rows_px",)).get("rows_px")
    if (not isinstance(rows, list) or len(rows) != 2
            or not all(isinstance(v, int | float) for v in rows)
            or not 0 <= rows[0] < rows[1] <= size[1]):
        raise _fail(path, f"{key}.rows_px", f"must be [top, bottom] rows inside the "
                                            f"{size[1]}-row frame, got {rows!r}")
    return float(rows[0]), float(rows[1])


def _ego_mask(path: Path | str, key: str, value: Any, size: tuple[int, int]) -> EgoMaskSpec:
    table = _table(path, key, value, ("hood_row_px", "boxes_px"))
    hood = table.get("hood_row_px")
    if hood is not None:
        hood = _number(path, f"{key}.hood_row_px", hood, 1, size[1])
    boxes = table.get("boxes_px", [])
    if not isinstance(boxes, list):
        raise _fail(path, f"{key}.boxes_px", f"must be a list of [x0, y0, x1, y1], got {boxes!r}")
    return EgoMaskSpec(hood, tuple(_box(path, f"{key}.boxes_px[{i}]", b, size)
                                   for i, b in enumerate(boxes)))


def _camera(path: Path | str, name: str, value: Any) -> CameraSpec:
    table = _table(path, name, value, ("size_px", "file_glob", "overlay", "stopline", "head_crop",
                                       "motion", "camera", "ego_mask"))
    size = table.get("size_px", list(PROFILE_SIZES_PX[name]))
    if (not isinstance(size, list) or len(size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size)):
        raise _fail(path, f"{name}.size_px",
                    f"must be [width, height] positive integers, got {size!r}")
    size_t = (size[0], size[1])
    glob = table.get("file_glob", f"{name}*")
    if not isinstance(glob, str) or not glob:
        raise _fail(path, f"{name}.file_glob", f"must be a non-empty string, got {glob!r}")
    boxes = {f"{roi}_box_px": _box(
                 path, f"{name}.{roi}.box_px",
                 _table(path, f"{name}.{roi}", table[roi], ("box_px",)).get("box_px"), size_t)
             for roi in ("stopline", "head_crop") if roi in table}
    overlay = table.get("overlay")
    motion = table.get("motion")
    camera = table.get("camera")
    ego = table.get("ego_mask")
    return CameraSpec(
        size_t, glob,
        overlay=None if overlay is None else _overlay(path, f"{name}.overlay", overlay, size_t),
        motion_rows_px=None if motion is None else _rows(path, f"{name}.motion", motion, size_t),
        geometry=(CameraGeometry() if camera is None
                  else _geometry(path, f"{name}.camera", camera)),
        ego_mask=None if ego is None else _ego_mask(path, f"{name}.ego_mask", ego, size_t),
        **boxes)


def camera_section(name: str, table: dict[str, Any], path: Path | str = PROFILE_NAME) -> CameraSpec:
    """One camera's section from its TOML table (as parsed), validated like the whole file."""
    return _camera(path, name, table)


def _kind(default: Any) -> tuple[str, Callable[[Any], bool]]:
    """What a parameter's value must be, judged by its default's type."""
    if isinstance(default, bool):
        return "true or false", lambda v: isinstance(v, bool)
    if isinstance(default, int | float):
        return "a number", lambda v: isinstance(v, int | float) and not isinstance(v, bool)
    return "a string", lambda v: isinstance(v, str)


def _processors(path: Path | str, value: Any,
                defaults: Mapping[str, Mapping[str, Any]]) -> Mapping[str, Mapping[str, Any]]:
    tables = _table(path, "processors", value, tuple(defaults))
    out = {}
    for name, table in tables.items():
        known = defaults[name]
        params = _table(path, f"processors.{name}", table, tuple(known))
        for key, v in params.items():
            what, ok = _kind(known[key])
            if not ok(v):
                raise _fail(path, f"processors.{name}.{key}", f"must be {what}, got {v!r}")
        out[name] = dict(params)
    return out


def processor_defaults() -> dict[str, Mapping[str, Any]]:
    """Each processor's parameters and defaults (imported here, late: the processors read
    profiles, so this module cannot import them at its top)."""
    from drivelake.processors.registry import PROCESSORS

    return {name: cls.defaults for name, cls in PROCESSORS.items()}


def parse_profile(text: str, path: Path | str = PROFILE_NAME, *, for_ingest: bool = True,
                  defaults: Mapping[str, Mapping[str, Any]] | None = None) -> Profile:
    """Validate the TOML text of a profile; ProfileError names the file and key.

    `for_ingest=False` accepts a profile without time zone or scene overlay (checking a model
    on one file needs only the crop and the processors' parameters).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{path}: not valid TOML ({exc})") from None
    if unknown := sorted(set(data) - set(TOP_KEYS)):
        raise _fail(path, unknown[0], f"unknown key; known: {', '.join(TOP_KEYS)}")
    tz = data.get("time_zone")
    if tz is None and for_ingest:
        raise _fail(path, "time_zone", "missing; an IANA name such as 'America/New_York'")
    if tz is not None:
        if not isinstance(tz, str):
            raise _fail(path, "time_zone", f"must be an IANA name such as 'America/New_York' "
                                           f"(a string), got {tz!r}")
        try:
            zoneinfo.ZoneInfo(tz)
        except (zoneinfo.ZoneInfoNotFoundError, ValueError):
            raise _fail(path, "time_zone", f"unknown time zone {tz!r}") from None
    cameras = {name: _camera(path, name, data[name]) for name in CAMERAS if name in data}
    clock = _clock(path, data.get("clock", {}))
    if clock.source == "overlay" and cameras.get("scene", default_camera("scene")).overlay is None:
        raise _fail(path, "scene.overlay", "missing ([clock] source = 'overlay' reads the drive "
                                           "clock from it)")
    limits = _table(path, "ingest", data.get("ingest", {}), ("max_speed_mps", "max_accel_mps2"))
    numbers = {}
    for key, default in (("max_speed_mps", 70.0), ("max_accel_mps2", 8.0)):
        numbers[key] = _number(path, f"ingest.{key}", limits.get(key, default))
        if numbers[key] <= 0:
            raise _fail(path, f"ingest.{key}", f"must be a positive number, got {limits[key]!r}")
    vehicle = data.get("vehicle", "")
    if not isinstance(vehicle, str):
        raise _fail(path, "vehicle", f"must be a string, got {vehicle!r}")
    processors = _processors(path, data.get("processors", {}),
                             processor_defaults() if defaults is None else defaults)
    privacy = _table(path, "privacy", data.get("privacy", {}), ("zones",))
    zones = privacy.get("zones")
    if zones is not None and (not isinstance(zones, str) or not zones):
        raise _fail(path, "privacy.zones", f"must be a GeoJSON file name, got {zones!r}")
    zones_file = str((Path(path).parent / zones).resolve()) if zones else None
    return Profile(str(path), vehicle, tz or "", cameras, processors=processors, clock=clock,
                   zones_file=zones_file,
                   **numbers)


def load_profile(path: Path | str, *, for_ingest: bool = True) -> Profile:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ProfileError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_profile(text, path, for_ingest=for_ingest)
