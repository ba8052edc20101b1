"""The state of a detected traffic light (red, amber, green, unknown) from its lit lamp.

A lit lamp is the brightest coloured part of the signal head's box: among the pixels with some
colour (saturation >= 40 of 255, brightness >= 100: not the grey or white sky around a thin
head, not the dark unlit lenses), those within 85 % of the highest saturation x brightness, and
never fewer than the two strongest: the video's halved colour resolution can leave a lamp of a
few pixels with one pixel far stronger than the rest, alone within 85 % (on a glare drive of the
simulator's `hard` seed 10101, green heads 10-13 px wide read `unknown` for it).
Ranking by both, not brightness alone: under glare the pale fringe where the housing meets the
sky (or a compression artefact's cyan edge) is as bright as the lamp but far less saturated,
and on the `hard` preset it outvoted a red lamp of a few pixels. Their hues vote
(OpenCV hue, 0-180): red below 12 or from 160, amber 12-34, green 35-100 (LED greens run to
cyan; a lamp washed out by glare keeps its hue at low saturation). A state holds 60 % of the
votes; otherwise the lit pixels' centre along the head's long side decides (top or left third
red, middle amber, bottom or right green: the lamp order of vertical and horizontal heads).
Boxes under 8 px on their long side, or with fewer than 2 lit pixels, are `unknown`.

A vertical head cut by the frame's top edge (a car halted under a near-side signal) shows its
lower lamps only. Where nothing in view is lit and the part in view is 1.2-2.4 times as tall as
it is wide (its amber and green lamps, dark, with the top lamp out of the frame), the lit lamp
is the one above the frame: red (heads put red on top). Shorter than that, only the green lamp
may be in view and the red or the amber may be lit: `unknown`. On the simulator's `hard`
cohorts these cut heads were 8-10 % of the light boxes of 20 px or more, all read `unknown`
or read from the sky beside the housing.

Cut further, the head shows its green lamp only, and a frame alone cannot tell red from amber.
A light does not go from red to amber, though (red gives way to green, in view at the bottom):
so a head read red keeps reading red on the next detection frames while it stays cut at the
top, shows at least half its width of height (half the green lamp) and nothing in view is lit
(`red_carried`, over the rows of a drive in frame order).

Pixels that look like what surrounds the box (hue within 10, saturation within 20 and
brightness within 15 % of the median of a ring around it) are the sky or the wall behind a
thin head, not a lamp: a bluish sky under glare (saturation 40-48) was the brightest coloured
part of 6-10 px wide heads on the simulator's `hard` day drives and read green or amber.
"""

from __future__ import annotations

from typing import Any, Final

import cv2
import numpy as np

STATES: Final = ("red", "amber", "green", "unknown")
MIN_LONG_SIDE_PX: Final = 8
MIN_LIT_PX: Final = 2
LIT_OF_BRIGHTEST: Final = 0.85
MIN_LIT_VALUE: Final = 100
MIN_LIT_SATURATION: Final = 40
MAJORITY: Final = 0.6
TOP_EDGE_PX: Final = 1.0  # a box starting this near the frame's top is cut by it
CUT_HEAD_ASPECT: Final = (1.2, 2.4)  # height over width of a head cut by the top: 2 lamps showing
CARRY_MIN_ASPECT: Final = 0.5  # a red carried while this much of the head's height shows
CARRY_STEPS: Final = 2  # from a detection this many detection frames back at most
CARRY_OVERLAP: Final = 0.5  # sharing this share of the narrower box's columns: the same head
RING_PX: Final = 3  # the surroundings: this wide a ring outside the box
LIKE_HUE: Final = 10
LIKE_SATURATION: Final = 20
LIKE_VALUE: Final = 0.15


def _like_surroundings(hsv: np.ndarray, ring_hsv: np.ndarray) -> np.ndarray:
    """Per pixel of `hsv` (the box): whether it looks like the median of `ring_hsv`."""
    if not len(ring_hsv):
        return np.zeros(hsv.shape[:2], bool)
    hue_bg, sat_bg, val_bg = np.median(ring_hsv.astype(np.float32), axis=0)
    hue, sat, val = (hsv[..., k].astype(np.float32) for k in range(3))
    hue_gap = np.abs((hue - hue_bg + 90.0) % 180.0 - 90.0)
    return ((hue_gap <= LIKE_HUE) & (np.abs(sat - sat_bg) <= LIKE_SATURATION)
            & (np.abs(val - val_bg) <= LIKE_VALUE * max(val_bg, 1.0)))


def _box_and_ring(bgr: np.ndarray, x0: int, y0: int, x1: int, y1: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The box's HSV pixels (h, w, 3) and those of a RING_PX-wide ring just outside it (inside
    the frame; n, 3), from one conversion."""
    h_px, w_px = bgr.shape[:2]
    a0, b0 = max(0, x0 - RING_PX), max(0, y0 - RING_PX)
    a1, b1 = min(w_px, x1 + RING_PX), min(h_px, y1 + RING_PX)
    around = cv2.cvtColor(np.ascontiguousarray(bgr[b0:b1, a0:a1]), cv2.COLOR_BGR2HSV)
    outside = np.ones(around.shape[:2], bool)
    outside[y0 - b0:y1 - b0, x0 - a0:x1 - a0] = False
    return around[y0 - b0:y1 - b0, x0 - a0:x1 - a0], around[outside]


def _hue_state(hue: np.ndarray) -> np.ndarray:
    """Per lit pixel: 0 red, 1 amber, 2 green, 3 none of them (blue, magenta)."""
    out = np.full(hue.shape, 3)
    out[(hue < 12) | (hue >= 160)] = 0
    out[(hue >= 12) & (hue < 35)] = 1
    out[(hue >= 35) & (hue <= 100)] = 2
    return out


def _above_the_frame(box_px: tuple[float, float, float, float], width_px: int,
                     height_px: int) -> str:
    """The state of a head none of whose lamps in view is lit: red where the box is a vertical
    head cut by the frame's top edge with its two lower lamps in view, otherwise unknown."""
    low, high = CUT_HEAD_ASPECT
    if box_px[1] <= TOP_EDGE_PX and low * width_px <= height_px <= high * width_px:
        return "red"
    return "unknown"


def light_state(bgr: np.ndarray, box_px: tuple[float, float, float, float]) -> str:
    """The state of the signal head inside `box_px` (x0, y0, x1, y1) of a BGR frame."""
    h_px, w_px = bgr.shape[:2]
    x0, y0 = max(0, int(box_px[0])), max(0, int(box_px[1]))
    x1, y1 = min(w_px, int(np.ceil(box_px[2]))), min(h_px, int(np.ceil(box_px[3])))
    if max(x1 - x0, y1 - y0) < MIN_LONG_SIDE_PX or min(x1 - x0, y1 - y0) < 1:
        return "unknown"
    hsv, ring = _box_and_ring(bgr, x0, y0, x1, y1)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2].astype(np.float32)
    coloured = ((sat >= MIN_LIT_SATURATION) & (val >= MIN_LIT_VALUE)
                & ~_like_surroundings(hsv, ring))
    strength = np.where(coloured, sat.astype(np.float32) * val, 0.0)
    least = min(LIT_OF_BRIGHTEST * float(strength.max()),
                float(np.sort(strength, axis=None)[-MIN_LIT_PX]))
    lit = coloured & (strength >= least)
    if int(lit.sum()) < MIN_LIT_PX:
        return _above_the_frame(box_px, x1 - x0, y1 - y0)
    votes = np.bincount(_hue_state(hue[lit].astype(np.int32)), minlength=4)[:3]
    if votes.sum() and votes.max() >= MAJORITY * lit.sum():
        return STATES[int(votes.argmax())]
    ys, xs = np.nonzero(lit)
    vertical = (y1 - y0) >= (x1 - x0)
    along = ys.mean() / (y1 - y0) if vertical else xs.mean() / (x1 - x0)
    return STATES[min(2, int(along * 3))]


def red_carried(rows: list[dict[str, Any]], step_frames: int) -> list[dict[str, Any]]:
    """The detection rows (frame order) with `unknown` traffic lights cut by the frame's top
    read `red` where the same head (columns overlapping by CARRY_OVERLAP) read red on one of
    the last CARRY_STEPS detection frames and at least CARRY_MIN_ASPECT of its width in height
    is in view (see the module docstring)."""
    out: list[dict[str, Any]] = []
    red_boxes: dict[int, list[tuple[float, float]]] = {}  # frame -> red heads' columns
    for row in rows:
        if row["class"] == "traffic light":
            x0, y0, x1, y1 = (float(row[k]) for k in ("x0_px", "y0_px", "x1_px", "y1_px"))
            if (row["light_state"] == "unknown" and y0 <= TOP_EDGE_PX
                    and y1 - y0 >= CARRY_MIN_ASPECT * (x1 - x0)
                    and any(_same_columns((x0, x1), seen)
                            for k in range(1, CARRY_STEPS + 1)
                            for seen in red_boxes.get(int(row["frame"]) - k * step_frames, []))):
                row = {**row, "light_state": "red"}
            if row["light_state"] == "red":
                red_boxes.setdefault(int(row["frame"]), []).append((x0, x1))
        out.append(row)
    return out


def _same_columns(a: tuple[float, float], b: tuple[float, float]) -> bool:
    shared = min(a[1], b[1]) - max(a[0], b[0])
    return shared >= CARRY_OVERLAP * min(a[1] - a[0], b[1] - b[0])
