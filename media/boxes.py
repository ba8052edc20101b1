"""Profile boxes: `[x0, y0, x1, y1]` given in pixels of one frame size, used at another.

A vehicle profile states its boxes (stop-line ROI, head crop) for the frame size it names;
processors and the explorer both need them in the pixels of the video at hand.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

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
