"""Traffic-light state from the lit lamp: drawn heads of known state."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from drivelake.processors.light_state import light_state

LAMPS_BGR = {"red": (40, 40, 230), "amber": (20, 170, 250), "green": (120, 230, 60)}
DARK_BGR = (30, 35, 35)


def _head(lit: str | None, vertical: bool = True, size_px: int = 60, lamp_bgr=None) -> tuple:
    """A grey frame with a dark signal head at (100, 50); the `lit` lamp on, the others dim."""
    frame = np.full((300, 400, 3), 150, np.uint8)
    long_px, short_px = size_px, size_px // 3
    w, h = (short_px, long_px) if vertical else (long_px, short_px)
    cv2.rectangle(frame, (100, 50), (100 + w, 50 + h), DARK_BGR, -1)
    for k, state in enumerate(("red", "amber", "green")):
        centre = ((100 + w // 2, 50 + int(h * (k + 0.5) / 3)) if vertical
                  else (100 + int(w * (k + 0.5) / 3), 50 + h // 2))
        on = lamp_bgr or LAMPS_BGR[state]
        colour = on if state == lit else tuple(int(c * 0.25) for c in LAMPS_BGR[state])
        cv2.circle(frame, centre, max(1, int(short_px * 0.33)), colour, -1, cv2.LINE_AA)
    return frame, (100.0, 50.0, 100.0 + w, 50.0 + h)


@pytest.mark.parametrize("state", ["red", "amber", "green"])
@pytest.mark.parametrize("vertical", [True, False])
def test_the_lit_lamp_gives_the_state(state, vertical):
    frame, box = _head(state, vertical)
    assert light_state(frame, box) == state


def test_a_white_washed_lamp_is_placed_by_its_position():
    frame, box = _head("green", lamp_bgr=(235, 235, 235))  # no hue left: glare
    assert light_state(frame, box) == "unknown"  # unsaturated: nothing lit to read
    frame, box = _head("green", lamp_bgr=(200, 60, 200))  # a magenta cast: hue says nothing
    assert light_state(frame, box) == "green"  # its place at the bottom does


def test_a_lamp_of_a_few_pixels_with_one_standing_out_is_read():
    """A 12 x 28 px head under glare (simulator `hard` seed 10101): the video's halved colour
    resolution leaves its green lamp one pixel far stronger than the rest (saturation x
    brightness 19100 against 15900 and below), alone within 85% of the strongest: too few
    to read, `unknown`. The two strongest of the box's coloured pixels are always lit."""
    frame = np.full((300, 400, 3), 150, np.uint8)
    frame[50:78, 100:112] = DARK_BGR
    for (y, x), (sat, val) in {(70, 105): (147, 130), (70, 106): (129, 123),
                               (71, 105): (97, 163), (71, 106): (81, 139)}.items():
        frame[y, x] = cv2.cvtColor(np.uint8([[[65, sat, val]]]), cv2.COLOR_HSV2BGR)[0, 0]
    assert light_state(frame, (100.0, 50.0, 112.0, 78.0)) == "green"


def test_a_dark_or_tiny_head_is_unknown():
    frame, box = _head(None)
    assert light_state(frame, box) == "unknown"
    frame, box = _head("red", size_px=6)
    assert light_state(frame, box) == "unknown"


def test_a_box_reaching_past_the_frame_is_read_inside_it():
    frame, (x0, y0, x1, y1) = _head("red")
    assert light_state(frame, (x0, y0 - 80, x1, y1)) == "red"


def test_a_thin_head_against_a_bright_bluish_sky_reads_its_lamp_not_the_sky():
    """A 6 px wide head under glare: its box holds a margin of sky (hue 98, saturation 46,
    brighter than the lamp), which was the brightest coloured part of the box and read green.
    The sky around the box is the same, so those pixels are not a lamp."""
    sky_bgr = tuple(int(c) for c in cv2.cvtColor(np.uint8([[[98, 46, 177]]]),
                                                 cv2.COLOR_HSV2BGR)[0, 0])
    frame = np.full((200, 300, 3), sky_bgr, np.uint8)
    cv2.rectangle(frame, (101, 50), (106, 67), DARK_BGR, -1)
    for k, state in enumerate(("red", "amber", "green")):
        on = (60, 60, 150) if state == "red" else tuple(int(c * 0.25) for c in LAMPS_BGR[state])
        cv2.circle(frame, (103, 53 + 6 * k), 2, on, -1)
    assert light_state(frame, (100.0, 49.0, 108.0, 69.0)) == "red"


def test_a_small_saturated_lamp_outranks_a_bright_pale_fringe():
    """Under glare the box's edge holds pale pixels (hue 88, saturation 50) as bright as the
    red lamp of a few pixels: ranked by brightness alone they outvoted it and read green. The
    lamp is what is both bright and saturated."""
    sky_bgr = tuple(int(c) for c in cv2.cvtColor(np.uint8([[[104, 38, 182]]]),
                                                 cv2.COLOR_HSV2BGR)[0, 0])
    fringe_bgr = tuple(int(c) for c in cv2.cvtColor(np.uint8([[[88, 50, 182]]]),
                                                    cv2.COLOR_HSV2BGR)[0, 0])
    frame = np.full((200, 300, 3), sky_bgr, np.uint8)
    cv2.rectangle(frame, (100, 50), (109, 70), DARK_BGR, -1)
    frame[52:62, 100] = fringe_bgr  # the left edge, half-way down
    red_bgr = tuple(int(c) for c in cv2.cvtColor(np.uint8([[[172, 170, 175]]]),
                                                 cv2.COLOR_HSV2BGR)[0, 0])
    frame[53:55, 104:106] = red_bgr
    assert light_state(frame, (100.0, 50.0, 110.0, 71.0)) == "red"


@pytest.mark.parametrize("lit, shown_lamps, expected", [
    (None, 2, "red"),  # amber and green in view, dark: the lamp above the frame is lit
    ("green", 2, "green"),  # a lamp in view that is lit is read as ever
    ("amber", 2, "amber"),
    (None, 1, "unknown"),  # only the green lamp in view: red or amber may be lit
])
def test_a_head_cut_by_the_frames_top_edge(lit, shown_lamps, expected):
    """A car halted under a near-side signal sees the head cut by the top of the frame."""
    frame, (x0, y0, x1, y1) = _head(lit)
    lamp_px = (y1 - y0) / 3
    cut_row = int(y1 - shown_lamps * lamp_px)
    shown = np.ascontiguousarray(frame[cut_row:])
    assert light_state(shown, (x0, 0.0, x1, y1 - cut_row)) == expected


def test_a_dark_head_clear_of_the_frames_edge_stays_unknown():
    frame, (x0, y0, x1, y1) = _head(None)
    lamp_px = (y1 - y0) / 3
    assert light_state(frame, (x0, y0 + lamp_px, x1, y1)) == "unknown"  # 2 lamps tall, not cut


def _light(frame: int, y0: float, y1: float, state: str, x0: float = 100.0) -> dict:
    return {"frame": frame, "class": "traffic light", "x0_px": x0, "y0_px": y0,
            "x1_px": x0 + 30.0, "y1_px": y1, "light_state": state}


def test_a_red_head_leaving_the_frame_top_stays_red_while_its_green_lamp_shows():
    """Seed 9898: a red head read red, then cut by the top until only its green lamp showed
    (height 0.66 of its width), `unknown` on 13 frames. Red gives way to green, which is in
    view: the head stays red while half its green lamp shows, and only the same head does."""
    from drivelake.processors.light_state import red_carried

    rows = [_light(0, 40.0, 130.0, "red"),
            _light(3, 0.0, 45.0, "unknown"),  # cut: 1.5 widths of height show
            _light(6, 0.0, 20.0, "unknown"),  # 0.67 widths: the green lamp
            _light(6, 0.0, 20.0, "unknown", x0=400.0),  # another head, never read red
            _light(9, 0.0, 12.0, "unknown"),  # 0.4 widths: the green lamp half gone
            _light(12, 0.0, 20.0, "unknown"),  # two steps after a red: across the miss
            _light(21, 0.0, 20.0, "unknown")]  # three steps after the last red: not
    states = [r["light_state"] for r in red_carried(rows, step_frames=3)]
    assert states == ["red", "red", "red", "unknown", "unknown", "red", "unknown"]
