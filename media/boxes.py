"""Profile boxes: `[x0, y0, x1, y1]` given in pixels of one frame size, used at another.

A vehicle profile states its boxes (stop-line ROI, head crop) for the frame size it names;
processors and the explorer both need them in the pixels of the video at hand.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Final

# the frame size a profile's boxes refer to when it names none (as ingest's profile reader)
PROFILE_SIZES_PX: Final = {"scene": (1920, 1080), "cabin": (1280, 720)}


def scale_box(box_px: Sequence[float], from_size: Sequence[int],
              to_size: Sequence[int]) -> tuple[int, int, int, int]:
    """`box_px` in `from_size` (width, height) pixels -> rounded `to_size` pixels."""
    sx, sy = to_size[0] / from_size[0], to_size[1] / from_size[1]
    x0, y0, x1, y1 = box_px
    return round(x0 * sx), round(y0 * sy), round(x1 * sx), round(y1 * sy)


def inside(box: Sequence[int], size: Sequence[int]) -> bool:
    """Whether the box is non-empty and lies within a frame of `size` (width, height)."""
    return 0 <= box[0] < box[2] <= size[0] and 0 <= box[1] < box[3] <= size[1]


def profile_box(camera_profile: Mapping[str, Any], table_name: str, camera: str,
                size: Sequence[int]) -> tuple[int, int, int, int]:
    """The profile's `[<camera>.<table_name>] box_px` in pixels of a `size` (width, height)
    video; a missing box or one outside the frame is a ValueError naming it."""
    table = camera_profile.get(table_name) or {}
    where = f"[{camera}.{table_name}] box_px"
    if "box_px" not in table:
        raise ValueError(f"profile has no {where}")
    box = scale_box(table["box_px"], camera_profile.get("size_px", PROFILE_SIZES_PX[camera]), size)
    if not inside(box, size):
        raise ValueError(f"{where} {table['box_px']} lies outside the {size[0]}x{size[1]} frame")
    return box
