"""Lift a veil off a scene frame before detection: sun glare on the windscreen, haze, fog.

A veil pulls every pixel toward white: `I = J (1 - v) + 255 v`, with `v` varying slowly over
the frame (strongest around a low sun). Under it a signal head's dark housing and its lit lamp
both fade into the bright sky, and a detector trained on clear scenes misses them. The veil is
estimated by the dark-channel prior (He, Sun and Tang, 2009): in a clear scene almost every
small patch holds some pixel dark in at least one colour channel (a shadow, a window, the
housing, any saturated colour), so the darkest channel over a patch measures the veil there.
The estimate is made on a small copy (the veil is smooth), smoothed, and inverted: `J = (I -
255 v) / max(1 - v, MIN_TRANSMISSION)`. A dark channel up to DARK_FLOOR counts as no veil: a
night frame's black level and sensor noise are not glare, and lifting them would crush the
little a night frame shows.

A clear day's sky has a bright dark channel too, and lifting it as a veil lowered the detector's
scores on small stop signs. So a frame is lifted only where the veil lies over all of it, as
glare scattered in the windscreen does: by the veil over its least-veiled quarter
(GATE_QUANTILE), not at all up to GATE_FROM, fully from GATE_FULL (on the simulator's drives
a clear day's quarter holds at most 0.03-0.04; glare 0.05-0.19). Night frames hold no veil
(their dark channel is black) and pass unchanged. Under a lifted veil the colours of lit
lamps come back saturated, so the light state is read from the lifted frame.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

ESTIMATE_WIDTH_PX: Final = 160  # the veil is estimated on a copy this wide
PATCH_SHARE: Final = 1 / 64  # of the frame's width: the dark channel's patch radius
SMOOTH_SHARE: Final = 1 / 20  # of the copy's width: sigma of the veil's smoothing
KEEP_VEIL: Final = 0.05  # of the estimated veil left in (the prior's omega 0.95): depth cue
DARK_FLOOR: Final = 40.0  # a dark channel up to this grey level is the scene's, not a veil
GATE_QUANTILE: Final = 0.25  # the veil over the frame's least-veiled quarter...
GATE_FROM, GATE_FULL = 0.04, 0.08  # ...from which the veil is lifted, in part, then fully
MIN_TRANSMISSION: Final = 0.1  # the largest gain is 10x: beyond, noise is all that is lifted


def veil(bgr: np.ndarray) -> np.ndarray | None:
    """The veil's strength per pixel, 0..1 (float32, the frame's size); None where the frame
    holds none to lift (see the gate in the module docstring)."""
    h, w = bgr.shape[:2]
    scale = ESTIMATE_WIDTH_PX / w
    small = cv2.resize(bgr, (ESTIMATE_WIDTH_PX, max(1, round(h * scale))),
                       interpolation=cv2.INTER_AREA)
    radius = max(1, round(w * PATCH_SHARE * scale))
    dark = cv2.erode(small.min(axis=2), np.ones((2 * radius + 1, 2 * radius + 1), np.uint8))
    smooth = cv2.GaussianBlur(dark.astype(np.float32), (0, 0), ESTIMATE_WIDTH_PX * SMOOTH_SHARE)
    strength = np.maximum(smooth - DARK_FLOOR, 0.0) * ((1.0 - KEEP_VEIL) / (255.0 - DARK_FLOOR))
    share = np.clip((np.quantile(strength, GATE_QUANTILE) - GATE_FROM) / (GATE_FULL - GATE_FROM),
                    0.0, 1.0)
    if share == 0.0:
        return None
    return cv2.resize(strength * share, (w, h), interpolation=cv2.INTER_LINEAR)


def dehazed(bgr: np.ndarray) -> np.ndarray:
    """The frame with its veil lifted (uint8 BGR, same size); the frame itself where it holds
    no veil."""
    v = veil(bgr)
    if v is None:
        return bgr
    gain = 1.0 / np.maximum(1.0 - v, MIN_TRANSMISSION)
    gain3, offset3 = cv2.merge([gain] * 3), cv2.merge([255.0 * v * gain] * 3)
    lifted = cv2.subtract(cv2.multiply(bgr.astype(np.float32), gain3), offset3)
    return np.clip(lifted, 0, 255).astype(np.uint8)
