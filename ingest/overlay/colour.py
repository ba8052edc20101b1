"""Overlay text of one colour told from the scene behind it by its chroma.

Yellow text drawn over the scene (no band) shares its brightness with a sunlit wall or a grey
building edge, which OCR then reads as a stroke (`17 MPH` for `7 MPH` beside a pale stripe).
Its chroma does not: yellow has far less blue than grey or white (Cb about 35 of 255 against
128), so weighting the luma by how yellow each pixel is leaves the text on black, as a band
would. The decoder's own chroma plane is used, so no colour conversion of the frame is paid.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

TEXT_COLOURS: Final = ("any", "yellow")
NEUTRAL_CB: Final = 128
YELLOW_MIN_DROP: Final = 20  # Cb this far below neutral starts to count as yellow ...
YELLOW_FULL_DROP: Final = 60  # ... and from this far it counts fully
YELLOW_TEXT_SHARE: Final = 0.015  # of a field box's pixels yellow and bright: yellow text
BRIGHT_LUMA: Final = 100


def yellowness(cb: np.ndarray) -> np.ndarray:
    """0 (grey, white, blue) .. 1 (saturated yellow) per pixel of a Cb (blue-difference) plane."""
    drop = NEUTRAL_CB - cb.astype(np.float32)
    return np.clip((drop - YELLOW_MIN_DROP) / (YELLOW_FULL_DROP - YELLOW_MIN_DROP), 0, 1)


def yellow_only(luma: np.ndarray, cb: np.ndarray) -> np.ndarray:
    """The luma where the pixel is yellow, dark elsewhere (uint8, `luma`'s shape)."""
    return (luma.astype(np.float32) * yellowness(cb)).astype(np.uint8)


def yellow_only_bgr(bgr: np.ndarray) -> np.ndarray:
    """`yellow_only` of a BGR image (a still)."""
    ycrcb = cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb)
    return yellow_only(ycrcb[..., 0], ycrcb[..., 2])


def is_yellow_text(bgr: np.ndarray) -> bool:
    """Whether a field's box shows yellow text: enough of its pixels bright and yellow (white
    text over a sandy or sunlit scene stays below it: its Cb drops far less)."""
    ycrcb = cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb)
    yellow = (yellowness(ycrcb[..., 2]) >= 1) & (ycrcb[..., 0] >= BRIGHT_LUMA)
    return bool(yellow.mean() >= YELLOW_TEXT_SHARE)
