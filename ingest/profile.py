"""The vehicle profile (TOML): overlay boxes and format per camera, units, ROIs, camera set-up.

Boxes are `[x0, y0, x1, y1]` in pixels of the frame size the profile declares (`size_px`)
and are scaled to the actual video. Every problem is reported with the key that holds it.
"""

from __future__ import annotations

import tomllib
import zoneinfo
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from ingest.overlay.parse import DATE_ORDERS, SPEED_UNITS_MPS

PROFILE_NAME: Final = "profile.toml"
CAMERAS: Final = ("scene", "cabin")
DEFAULT_SIZES: Final = {"scene": (1920, 1080), "cabin": (1280, 720)}


class ProfileError(ValueError):
    """A profile that cannot be used; the message names the file and the key."""


Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class OverlaySpec:
    clock_box_px: Box | None = None  # time (and usually the date)
    date_box_px: Box | None = None  # only when the date is shown apart from the time
    speed_box_px: Box | None = None
    date_order: str = "YMD"
    speed_unit: str = "km/h"
    speed_lag_s: float = 0.0  # how long the shown speed trails the true speed


@dataclass(frozen=True)
class CameraSpec:
    size_px: tuple[int, int]
    file_glob: str
    overlay: OverlaySpec | None
    extra: dict[str, Any] = field(default_factory=dict)  # stopline, head_crop, camera, ...

    def scale_box(self, box: Box, width_px: int, height_px: int) -> tuple[int, int, int, int]:
        """`box` in pixels of a `width_px` x `height_px` frame, clipped to it."""
        sx, sy = width_px / self.size_px[0], height_px / self.size_px[1]
        x0, y0, x1, y1 = box
        return (max(0, round(x0 * sx)), max(0, round(y0 * sy)),
                min(width_px, round(x1 * sx)), min(height_px, round(y1 * sy)))


@dataclass(frozen=True)
class Profile:
    path: str
    vehicle: str
    time_zone: str
    cameras: dict[str, CameraSpec]
    max_speed_mps: float = 70.0
    max_accel_mps2: float = 8.0
    raw: dict[str, Any] = field(default_factory=dict, repr=False)


def _fail(path: Path | str, key: str, problem: str) -> ProfileError:
    return ProfileError(f"{path}: [{key}] {problem}")


def _box(path: Path | str, key: str, value: Any, size: tuple[int, int]) -> Box:
    if (not isinstance(value, list) or len(value) != 4
            or not all(isinstance(v, int | float) for v in value)):
        raise _fail(path, key, f"must be [x0, y0, x1, y1] numbers, got {value!r}")
    x0, y0, x1, y1 = (float(v) for v in value)
    if not (0 <= x0 < x1 <= size[0] and 0 <= y0 < y1 <= size[1]):
        raise _fail(path, key, f"box {value} is empty or outside the {size[0]}x{size[1]} frame")
    return x0, y0, x1, y1


def _overlay(path: Path | str, key: str, table: Any, size: tuple[int, int]) -> OverlaySpec:
    if not isinstance(table, dict):
        raise _fail(path, key, "must be a table")
    known = {"clock_box_px", "date_box_px", "speed_box_px", "date_order", "speed_unit",
             "speed_lag_s"}
    if unknown := set(table) - known:
        raise _fail(path, f"{key}.{sorted(unknown)[0]}", f"unknown key; known: {sorted(known)}")
    date_order = str(table.get("date_order", "YMD")).upper()
    if date_order not in DATE_ORDERS:
        raise _fail(path, f"{key}.date_order", f"must be one of {DATE_ORDERS}, got {date_order!r}")
    unit = str(table.get("speed_unit", "km/h")).lower()
    if unit not in SPEED_UNITS_MPS:
        raise _fail(path, f"{key}.speed_unit", f"must be one of {list(SPEED_UNITS_MPS)}, got {unit!r}")
    lag = table.get("speed_lag_s", 0.0)
    if not isinstance(lag, int | float) or not 0 <= lag <= 5:
        raise _fail(path, f"{key}.speed_lag_s", f"must be seconds in [0, 5], got {lag!r}")
    boxes = {name: _box(path, f"{key}.{name}", table[name], size)
             for name in ("clock_box_px", "date_box_px", "speed_box_px") if name in table}
    if "clock_box_px" not in boxes:
        raise _fail(path, f"{key}.clock_box_px", "missing (the overlay must show the time)")
    return OverlaySpec(**boxes, date_order=date_order, speed_unit=unit, speed_lag_s=float(lag))


def _camera(path: Path | str, name: str, table: Any) -> CameraSpec:
    if not isinstance(table, dict):
        raise _fail(path, name, "must be a table")
    size = table.get("size_px", list(DEFAULT_SIZES[name]))
    if (not isinstance(size, list) or len(size) != 2
            or not all(isinstance(v, int) and v > 0 for v in size)):
        raise _fail(path, f"{name}.size_px", f"must be [width, height] positive integers, got {size!r}")
    size_t = (size[0], size[1])
    glob = table.get("file_glob", f"{name}*")
    if not isinstance(glob, str) or not glob:
        raise _fail(path, f"{name}.file_glob", "must be a non-empty string")
    overlay = _overlay(path, f"{name}.overlay", table["overlay"], size_t) if "overlay" in table else None
    extra = {k: v for k, v in table.items() if k not in {"size_px", "file_glob", "overlay"}}
    for key, value in extra.items():
        if isinstance(value, dict) and "box_px" in value:
            _box(path, f"{name}.{key}.box_px", value["box_px"], size_t)
    return CameraSpec(size_t, glob, overlay, extra)


def parse_profile(text: str, path: Path | str = PROFILE_NAME) -> Profile:
    """Validate the TOML text of a profile; ProfileError names the file and key."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{path}: not valid TOML ({exc})") from None
    tz = data.get("time_zone")
    if not isinstance(tz, str):
        raise _fail(path, "time_zone", "missing; an IANA name such as 'America/New_York'")
    try:
        zoneinfo.ZoneInfo(tz)
    except (zoneinfo.ZoneInfoNotFoundError, ValueError):
        raise _fail(path, "time_zone", f"unknown time zone {tz!r}") from None
    if "scene" not in data:
        raise _fail(path, "scene", "missing (the scene camera's overlay and layout)")
    cameras = {name: _camera(path, name, data[name]) for name in CAMERAS if name in data}
    if cameras["scene"].overlay is None:
        raise _fail(path, "scene.overlay", "missing (the drive clock comes from the scene overlay)")
    limits = data.get("ingest", {})
    if not isinstance(limits, dict):
        raise _fail(path, "ingest", "must be a table")
    numbers = {}
    for key, default in (("max_speed_mps", 70.0), ("max_accel_mps2", 8.0)):
        value = limits.get(key, default)
        if not isinstance(value, int | float) or value <= 0:
            raise _fail(path, f"ingest.{key}", f"must be a positive number, got {value!r}")
        numbers[key] = float(value)
    return Profile(str(path), str(data.get("vehicle", "")), tz, cameras, raw=data, **numbers)


def load_profile(path: Path | str) -> Profile:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ProfileError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_profile(text, path)
